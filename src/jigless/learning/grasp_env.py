"""The grasp-learning environment of seed 000 §IV.C: the wrist camera over a part's feeder slot gives a
heightmap; an action (rotation, row, column) is executed as a top-down grasp at the CAD grasp height; the
reward is equation (1) of the gripper's distance from the part's centre, zero if the part was not lifted.

Rewards read the part's pose from the simulator (training rewards, like the evaluator, sit outside the
oracle wall); the policy sees only the heightmap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from jigless.cad.plan import AssemblyPlan
from jigless.cad.product import Product
from jigless.errors import IKError
from jigless.planning.tasks import Action, primitives
from jigless.pose import Pose
from jigless.runs.trial import knowledge_for
from jigless.sim.cell import Cell, tool_down
from jigless.sim.config import CellConfig
from jigless.sim.heightmap import Heightmap, heightmap
from jigless.sim.staging import place_upright
from jigless.sim.world import build_world
from jigless.skills.base import Knowledge
from jigless.skills.cad_guided import step_geometry
from jigless.skills.localize import camera_over

LOOK_STANDOFF_M = 0.18
"""Camera height above the part's top for the grasp heightmap [m]."""
LIFTED_M = 0.01
"""A grasp counts only if the part rose at least this far [m]."""


def jaw_yaw(rotation: int, rotations: int) -> float:
    """The tool yaw [rad] of Q-map rotation ``rotation`` of ``rotations``: a parallel gripper is the same
    turned by π, so the 2π/R steps are taken modulo π into [−π/2, π/2) (the wrist's comfortable range)."""
    return half_turn(2 * math.pi * rotation / rotations)


def half_turn(yaw: float) -> float:
    """``yaw`` [rad] taken modulo π into [−π/2, π/2): a parallel gripper is the same turned by π."""
    return (yaw + math.pi / 2) % math.pi - math.pi / 2


@dataclass(frozen=True)
class GraspEnvConfig:
    """crop_m: side of the heightmap [m]; pixels: its size [px]; spread_m: largest offset of the part from
    its slot [m]; rotations: R; alpha, eps_th: equation (1)'s parameters [1/m], [-]."""

    crop_m: float = 0.08
    pixels: int = 224
    spread_m: float = 0.015
    rotations: int = 16
    alpha: float = 200.0
    eps_th: float = 0.5


class GraspEnv:
    """One cell, reused across episodes; each episode stages one part near its slot and grasps it once."""

    def __init__(self, product: Product, plan: AssemblyPlan, cfg: CellConfig, env: GraspEnvConfig) -> None:
        self.product, self.plan, self.cfg, self.env = product, plan, cfg, env
        self.world = build_world(product, plan, cfg)
        self.cell = Cell(self.world, cfg)
        self.kn: Knowledge = knowledge_for(product, plan, self.world, cfg)
        self.part = plan.steps[0].part
        self.hm: Heightmap | None = None

    def reset(self, rng: np.random.Generator, part: str | None = None) -> Heightmap:
        """Stage ``part`` (default: a random one) at a random offset from its slot, look, return the
        heightmap of the crop centred on the slot."""
        names = [s.part for s in self.plan.steps]
        self.part = part or names[int(rng.integers(len(names)))]
        slot = self.kn.feeder_xy[self.part]
        for name in names:  # every part back at its slot; the target one offset
            place_upright(self.world, self.product.part(name), self.kn.feeder_xy[name])
        r = self.env.spread_m * math.sqrt(rng.uniform())
        a = rng.uniform(0, 2 * math.pi)
        place_upright(
            self.world, self.product.part(self.part), (slot[0] + r * math.cos(a), slot[1] + r * math.sin(a))
        )
        cell = self.cell
        cell.release()
        cell.set_payload(0.0)
        facts = self.kn.parts[self.part]
        cell.move_to(camera_over(cell, slot, facts.height + LOOK_STANDOFF_M))
        self.hm = heightmap(cell.capture_depth(), slot, self.env.crop_m, self.env.pixels)
        return self.hm

    def prior(self, hm: Heightmap) -> None:
        """Equation (3)'s prior (no CAD-informed one for grasping)."""
        return None

    def head(self) -> int:
        """The Q-network head of this episode: the grasp model has one."""
        return 0

    def case(self) -> str:
        """What this episode is about (for the log)."""
        return self.part

    def step(self, action: tuple[int, float, float]) -> float:
        """Grasp at the action (rotation, row, column; a fractional pixel allowed); eq. (1)'s reward."""
        from jigless.learning.heightmap_dqn import grasp_reward

        assert self.hm is not None, "reset() first"
        k, row, col = action
        x, y = self.hm.cell_center(row, col)
        yaw = jaw_yaw(k, self.env.rotations)
        step = next(s for s in self.plan.steps if s.part == self.part)
        facts = self.kn.parts[self.part]
        g = {p.action: p for p in primitives(step, *step_geometry(step, self.kn))}[Action.GRASP].tcp_height
        cell, w = self.cell, self.world
        down = tool_down(yaw)
        try:
            cell.move_to(Pose.from_arrays((x, y, facts.height + 0.05), down))
        except IKError:
            return 0.0  # an action the arm cannot reach earns nothing
        cell.move_linear(Pose.from_arrays((x, y, g), down), speed_mps=0.15)
        body = w.part_body[self.part]
        centre = w.data.xpos[body][:2].copy()  # oracle-ok: reward, the part's axis before the jaws close
        rest_z = float(w.data.xpos[body][2])  # oracle-ok: reward
        cell.grip()
        tcp = cell.tool_pose().p[:2]
        cell.move_linear(Pose.from_arrays((x, y, g + 0.03), down), speed_mps=0.25)
        lifted = float(w.data.xpos[body][2]) > rest_z + LIFTED_M  # oracle-ok: reward
        cell.release()
        if not lifted:
            return 0.0
        return grasp_reward(float(np.hypot(*(tcp - centre))), self.env.alpha, self.env.eps_th)
