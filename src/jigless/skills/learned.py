"""Learned skills (seed 000 §III.C–E): the heightmap deep-Q grasp and place models, with the STN's
compensation of equation (7). Behind the oracle wall: they see wrist-camera heightmaps and CAD heights.

Weights are looked up in ``$JIGLESS_WEIGHTS`` (a directory) or in the package's ``weights/`` directory:
``grasp.pt``, ``place.pt`` (from ``jigless train grasp|place``) and ``stn.pt`` (``jigless train stn``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

from jigless.cad.plan import AssemblyStep, JointType
from jigless.errors import ConfigError
from jigless.learning.grasp_env import LOOK_STANDOFF_M, GraspEnvConfig, jaw_yaw
from jigless.learning.heightmap_dqn import HeightmapQNet, Learner, action_prior, best_action
from jigless.learning.place_env import PlaceEnvConfig, look_at_area
from jigless.learning.stn import SpatialTransformer, compensate, warp
from jigless.learning.stn import load as load_stn
from jigless.planning.tasks import Action, primitives
from jigless.sim.cell import Cell, tool_down
from jigless.sim.heightmap import heightmap
from jigless.skills.base import Knowledge, Memory, SkillResult
from jigless.skills.cad_guided import (
    GRASP_WIDTH_TOL_M,
    CadPlaceInsert,
    grasp_at,
    place_insert_at,
    step_geometry,
)
from jigless.skills.localize import camera_over

PACKAGE_WEIGHTS = Path(__file__).resolve().parent.parent / "weights"
"""Shipped weights for the bundled sample product."""


def weights_file(name: str) -> Path:
    """``name`` in ``$JIGLESS_WEIGHTS`` or the shipped weights; a missing one is a ConfigError naming the
    command that makes it."""
    root = Path(os.environ.get("JIGLESS_WEIGHTS", PACKAGE_WEIGHTS))
    path = root / name
    if not path.exists():
        make = {"grasp.pt": "train grasp", "place.pt": "train place", "stn.pt": "train stn"}.get(
            name, "train"
        )
        raise ConfigError(
            f"no {name} in {root}: run `jigless {make}` and set JIGLESS_WEIGHTS to its directory"
        )
    return path


class LearnedGrasp:
    """Grasp from the feeder with the grasp Q-network: heightmap of the slot, argmax of Q·AP (eq. 4), a
    top-down grasp at the CAD grasp height."""

    name = "learned_grasp"

    def __init__(self, net: HeightmapQNet, env: GraspEnvConfig | None = None) -> None:
        self.net = net.eval()
        self.env = env or GraspEnvConfig()

    def run(self, cell: Cell, step: AssemblyStep, knowledge: Knowledge, memory: Memory) -> SkillResult:
        t0 = cell.time
        facts = knowledge.parts[step.part]
        slot = knowledge.feeder_xy[step.part]
        prims = {p.action: p for p in primitives(step, *step_geometry(step, knowledge))}
        cell.release()
        cell.move_to(camera_over(cell, slot, facts.height + LOOK_STANDOFF_M))
        hm = heightmap(cell.capture_depth(), slot, self.env.crop_m, self.env.pixels)
        prior = action_prior(hm.data)
        if not prior.any():
            return SkillResult(False, cell.time - t0, {"reason": "nothing at the feeder"})
        with torch.no_grad():
            k, row, col = best_action(self.net(torch.from_numpy(hm.data)), prior)
        x, y = hm.cell_center(row, col)
        down = tool_down(jaw_yaw(k, self.env.rotations))
        width = grasp_at(cell, facts, prims[Action.GRASP].tcp_height, (x, y), down)
        ok = abs(width - 2 * facts.outer_radius) < GRASP_WIDTH_TOL_M
        return SkillResult(ok, cell.time - t0, {"action": (k, row, col), "jaw_width_m": width})


class LearnedPlace:
    """Place and insert with the place Q-network. With the STN, the area's heightmap is aligned to the
    centred reference, the place model chooses on the aligned map (its training condition), and equation
    (7) moves that pose by the STN's (Δx, Δy, Δφ); without it the model chooses on the raw heightmap. The
    base goes to the assembly area as in the baseline (there is nothing to place it on)."""

    name = "learned_place"

    def __init__(
        self, net: HeightmapQNet, stn: SpatialTransformer | None, env: PlaceEnvConfig | None = None
    ) -> None:
        self.net = net.eval()
        self.stn = stn.eval() if stn is not None else None
        self.env = env or PlaceEnvConfig()
        self._base = CadPlaceInsert()

    def run(self, cell: Cell, step: AssemblyStep, knowledge: Knowledge, memory: Memory) -> SkillResult:
        if step.joint.type == JointType.BASE:
            return self._base.run(cell, step, knowledge, memory)
        t0 = cell.time
        area = knowledge.assembly_area
        hm = look_at_area(cell, area, self.env.crop_m, self.env.pixels)
        x_img = torch.from_numpy(hm.data)
        info: dict[str, object] = {}
        with torch.no_grad():
            if self.stn is not None:
                theta = self.stn.theta(x_img[None, None])
                aligned = warp(x_img[None, None], theta)[0, 0]
                k, row, col = best_action(self.net(aligned), action_prior(aligned.numpy()))
                x0, y0 = hm.cell_center(row, col)
                phi0 = 2 * np.pi * k / self.env.rotations
                x, y, phi = compensate((x0, y0, phi0), theta.numpy(), hm.pixel_m, self.env.pixels)
                info["stn_theta"] = theta.numpy().round(5).tolist()
            else:
                k, row, col = best_action(self.net(x_img), action_prior(hm.data))
                x, y = hm.cell_center(row, col)
                phi = 2 * np.pi * k / self.env.rotations
        info["place_xy"] = (round(x, 6), round(y, 6))
        down = tool_down((phi + np.pi / 2) % np.pi - np.pi / 2)  # the jaws are symmetric under a half turn
        reached, _res = place_insert_at(cell, step, knowledge, (x, y), down)
        return SkillResult(reached, cell.time - t0, info)


def learned_skills(use_stn: bool = True) -> tuple[LearnedGrasp, LearnedPlace]:
    """The learned skill pair from the weight files (see :func:`weights_file`)."""
    grasp = Learner.load_net(weights_file("grasp.pt"))
    place = Learner.load_net(weights_file("place.pt"))
    stn = load_stn(weights_file("stn.pt")) if use_stn else None
    return LearnedGrasp(grasp), LearnedPlace(place, stn)
