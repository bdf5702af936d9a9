"""The place-learning environment of seed 000 §IV.C: a stably grasped part over its receiving
sub-assembly; the wrist camera's heightmap of the assembly area; an action (rotation, row, column) placed
and inserted at the CAD heights; equation (2)'s reward from the parts' positions.

As in the paper, the target sub-assembly stands centred at the assembly area (``random_target`` displaces
it by up to ``displacement_m`` instead — the paper's "random setting"). Rewards read part poses from the
simulator (training rewards sit outside the oracle wall); the policy sees only the heightmap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import binary_opening

from jigless.cad.plan import AssemblyPlan, AssemblyStep, JointType
from jigless.cad.product import Part, Product
from jigless.errors import IKError
from jigless.learning.grasp_env import jaw_yaw
from jigless.learning.stn_data import REFERENCE_CROP_M, REFERENCE_STANDOFF_M
from jigless.planning.tasks import LIFT_M, Action, primitives
from jigless.pose import Pose
from jigless.runs.trial import knowledge_for
from jigless.sim.cell import Cell, tool_down
from jigless.sim.collision import turned_model
from jigless.sim.config import CellConfig
from jigless.sim.heightmap import Heightmap, heightmap
from jigless.sim.staging import hold_in_gripper, place_upright, stage_assembled
from jigless.sim.world import build_world
from jigless.skills.base import Knowledge, Memory
from jigless.skills.cad_guided import CadGrasp, declare_payload, place_insert_at, step_geometry
from jigless.skills.localize import camera_over


@dataclass(frozen=True)
class PlaceEnvConfig:
    """crop_m, pixels: the heightmap [m], [px] — the STN's reference view, so that the STN can align a
    displaced target to what the place model was trained on; rotations: R; eps_th: equation (2)'s
    tolerance [m]; random_target: displace the target by up to displacement_m [m] (the paper's failing
    setting); jitter_m: else displace it by up to this [m] (0: exactly centred, as the paper trains; with
    3 mm the shaft-into-bottom place was found in 8 % of 50 episodes against 60–90 % centred); pick: pick
    the moving part from its feeder with the CAD-guided grasp each episode (else it is
    put straight into the jaws at its CAD grasp height, ≈ 2× faster; the paper trains "with a stably
    grasped part"); cad_prior: act only where the heightmap shows the mating feature at its CAD height
    (:func:`cad_place_prior`) instead of equation (3)'s "anything above the table" — CAD knowledge
    narrowing the action space, as the paper's title promises, but not its equation (3)."""

    crop_m: float = REFERENCE_CROP_M
    pixels: int = 224
    rotations: int = 16
    eps_th: float = 0.001
    random_target: bool = False
    displacement_m: float = 0.05
    jitter_m: float = 0.0
    pick: bool = False
    cad_prior: bool = False


def grip_radius(part: Part, height_m: float) -> float:
    """Outer radius [m] of a turned part ``height_m`` [m] above its bottom (where the jaws close)."""
    tm = turned_model(part)
    if tm is None:
        return 0.5 * float(min(part.size[0], part.size[1]))
    z = height_m - 0.5 * float(part.size[2])  # band heights are about the part's bbox centre
    for b in tm.bands:
        if b.z0 - 1e-9 <= z <= b.z1 + 1e-9:
            f = (z - b.z0) / max(b.z1 - b.z0, 1e-12)
            return float(b.r_out0 + f * (b.r_out1 - b.r_out0))
    return float(max(b.r_out0 for b in tm.bands))


def look_at_area(cell: Cell, area: tuple[float, float], crop_m: float, pixels: int) -> Heightmap:
    """The heightmap of the assembly area as the STN's references see it: the wrist camera
    :data:`REFERENCE_STANDOFF_M` above the table over the area (a held part hangs out of its view). One
    collision-free joint move from wherever the tool is (a straight lift first failed over the farthest
    feeder slot, where the stretched arm cannot rise that high)."""
    cell.move_to(camera_over(cell, area, REFERENCE_STANDOFF_M))
    return heightmap(cell.capture_depth(), area, crop_m, pixels)


def place_head(step_index: int) -> int:
    """The place model's output head for the plan's step ``step_index`` (the base, step 0, has none)."""
    if step_index < 1:
        raise ValueError("the base step has no place model head")
    return step_index - 1


CAD_PRIOR_BAND_M = 0.0015
"""Half width of the height band of the CAD-informed place prior [m]."""
_yy, _xx = np.mgrid[-2:3, -2:3]
_FACE_DISC = _yy**2 + _xx**2 <= 4
"""The opening that keeps faces of the CAD prior: a disc of radius 2 px."""
COAXIAL_TOL_M = 0.001
"""Parts whose axes lie this close [m] in the CAD assembly share the moving part's axis."""


def cad_place_prior(
    heightmap_m: NDArray[np.floating[Any]],
    knowledge: Knowledge,
    step_index: int,
    band_m: float = CAD_PRIOR_BAND_M,
) -> NDArray[np.bool_] | None:
    """A CAD-informed action prior for placing step ``step_index``: the pixels whose height lies within
    ``band_m`` [m] of what the CAD says the camera sees on the moving part's seated axis — the top of the
    material on that axis among the parts assembled before (the floor of a blind bore, the end of a shaft).
    Equation (3) admits every pixel of the sub-assembly; this admits the mating feature's face only. None
    where the CAD gives no such height (hollow or non-turned parts) or no pixel matches: fall back to (3)."""
    plan = knowledge.plan
    if plan.steps[step_index].joint.type == JointType.BASE:
        return None

    def axis(i: int) -> NDArray[np.float64]:
        st = plan.steps[i]
        return np.asarray(st.offset_from_base[:2]) + np.asarray(knowledge.parts[st.part].axis_xy)

    here = axis(step_index)
    tops = []
    for i in range(step_index):
        top = knowledge.parts[plan.steps[i].part].axis_top_z
        if top is not None and float(np.hypot(*(axis(i) - here))) < COAXIAL_TOL_M:
            tops.append(top)
    if not tops:
        return None
    h = max(tops) - knowledge.parts[plan.base].bottom_z
    mask = np.abs(np.asarray(heightmap_m) - h) < band_m
    # a face, not the slope of an edge: a resampled (e.g. STN-aligned) map blends heights across a step,
    # so a thin ring at the band's height runs round every taller part's rim
    mask = binary_opening(mask, structure=_FACE_DISC)
    return np.asarray(mask, dtype=bool) if mask.any() else None


class PlaceEnv:
    """One cell, reused; each episode stages one placing step of the plan and places once."""

    def __init__(self, product: Product, plan: AssemblyPlan, cfg: CellConfig, env: PlaceEnvConfig) -> None:
        self.product, self.plan, self.cfg, self.env = product, plan, cfg, env
        self.world = build_world(product, plan, cfg)
        self.cell = Cell(self.world, cfg)
        self.kn = knowledge_for(product, plan, self.world, cfg)
        self.k = 1
        self.hm: Heightmap | None = None
        self.target_xy = cfg.assembly_area

    def reset(self, rng: np.random.Generator, k: int | None = None) -> Heightmap:
        """Stage placing step ``k`` (default: a random one): the parts before it assembled at the area (or
        displaced), the moving part picked from its feeder; return the heightmap of the area."""
        n = len(self.plan.steps)
        self.k = k if k is not None else int(rng.integers(1, n))
        area = self.cfg.assembly_area
        at = area
        spread = self.env.displacement_m if self.env.random_target else self.env.jitter_m
        if spread > 0:
            r = spread * math.sqrt(rng.uniform())
            a = rng.uniform(0, 2 * math.pi)
            at = (area[0] + r * math.cos(a), area[1] + r * math.sin(a))
        self.target_xy = at
        cell, w = self.cell, self.world
        cell.release()
        stage_assembled(w, self.product, self.plan, at, steps=self.k)
        step = self.plan.steps[self.k]
        if self.env.pick:  # the moving part from its feeder slot, by the CAD-guided grasp
            place_upright(w, self.product.part(step.part), self.kn.feeder_xy[step.part])
            CadGrasp().run(cell, step, self.kn, Memory())
        else:  # a stable, centred grasp at the CAD grasp height, staged
            self._hold(step)
        self.hm = look_at_area(cell, area, self.env.crop_m, self.env.pixels)
        return self.hm

    def _hold(self, step: AssemblyStep) -> None:
        """Put the moving part into the jaws as the CAD-guided grasp leaves it, high over the area."""
        cell, w = self.cell, self.world
        part = self.product.part(step.part)
        facts = self.kn.parts[step.part]
        prims = {p.action: p for p in primitives(step, *step_geometry(step, self.kn))}
        g = prims[Action.GRASP].tcp_height  # parts stand on the table: the TCP height is above their bottom
        lift = max(f.top_z for f in self.kn.parts.values()) + LIFT_M
        area = self.cfg.assembly_area
        cell.move_to(Pose.from_arrays((area[0], area[1] + 0.1, lift + g), tool_down()))
        hold_in_gripper(
            w, step.part, facts.height, 2 * grip_radius(part, g), g, 0.0, self.cfg.gripper.stroke_m
        )
        cell.grip()
        declare_payload(cell, facts, g)

    def prior(self, hm: Heightmap) -> NDArray[np.bool_] | None:
        """The CAD-informed action prior of this episode (None: equation (3)'s)."""
        return cad_place_prior(hm.data, self.kn, self.k) if self.env.cad_prior else None

    def head(self) -> int:
        """The Q-network head of this episode: one per placing step (step k ≥ 1 → head k − 1)."""
        return place_head(self.k)

    def case(self) -> str:
        """What this episode is about (for the log): the moving part."""
        return self.plan.steps[self.k].part

    def step(self, action: tuple[int, float, float]) -> float:
        """Place and insert at the action (rotation, row, column; a fractional pixel allowed);
        equation (2)'s reward."""
        from jigless.learning.heightmap_dqn import place_reward

        assert self.hm is not None, "reset() first"
        rot, row, col = action
        x, y = self.hm.cell_center(row, col)
        down = tool_down(jaw_yaw(rot, self.env.rotations))
        step = self.plan.steps[self.k]
        w = self.world
        try:
            place_insert_at(self.cell, step, self.kn, (x, y), down)
        except IKError:
            return 0.0  # an action the arm cannot reach earns nothing
        # reward: part A against the part it mates with, in the CAD frame of the assembly
        a = w.data.xpos[w.part_body[step.part]]  # oracle-ok: reward
        recv = step.joint.receiving or self.plan.base
        b = w.data.xpos[w.part_body[recv]]  # oracle-ok: reward
        off = np.asarray(step.offset_from_base) - np.asarray(self._offset(recv))
        rel = a - b - off
        dz = None if step.joint.type == JointType.BASE else float(rel[2])
        return place_reward(float(rel[0]), float(rel[1]), dz, self.env.eps_th)

    def _offset(self, part: str) -> tuple[float, float, float]:
        if part == self.plan.base:
            return (0.0, 0.0, 0.0)
        return next(s.offset_from_base for s in self.plan.steps if s.part == part)
