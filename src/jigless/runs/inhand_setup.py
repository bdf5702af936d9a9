"""Seed 003's cell as a run builds it (§4): the run's configuration, the toy car's cell with the iiwa and the
PGC gripper, the eye-in-hand camera calibrated by the robot, the hole pose taught, and the drift scenario's
knocks.

Building is a pure function of the configuration: a resumed run and a replay rebuild the same cell, the same
calibration, the same taught pose.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from jigless.cad import analyze, read_step
from jigless.errors import ConfigError
from jigless.learning.inhand_automl import AutoMLConfig
from jigless.pose import Pose, axis_angle_quat
from jigless.samples import export_sample
from jigless.sim.as_built import draw_mastering_offsets
from jigless.sim.config import CellConfig, ControlConfig, GripperConfig
from jigless.sim.eye_in_hand import CheckerboardSpec, DiscSpec, EyeInHand, EyeInHandRig, TableScene
from jigless.sim.grippers import gripper_model
from jigless.sim.toycar_cell import ToycarCell
from jigless.sim.world import true_tcp_pose
from jigless.skills.calibration import CalibrationPlan, calibrate, calibration_figures
from jigless.skills.inhand_correction import Thresholds
from jigless.skills.inhand_pick import PickPlan
from jigless.skills.wheel_detect import WheelSpec

DriftKind = Literal["camera", "station"]
BOARD = CheckerboardSpec()
BOARD_AT = (0.452, -0.038, 0.02)
"""Where the calibration board really lies (x, y, yaw) [m, m, rad] ..."""
BOARD_TAUGHT = (0.45, -0.04, 0.0)
"""... and where the calibration is told it lies."""
CAMERA_KNOCK = Pose.from_arrays((0.0007, -0.0007, 0.0), axis_angle_quat((0.6, 0.8, 0.0), math.radians(1.0)))
"""The drift scenario's knock on the camera mount: 1 mm sideways and 1° about a horizontal axis."""
STATION_SHIFT_M = (0.0, 0.0005)
"""The drift scenario's station shift [m]: along the fingers (the cell's tool yaw is 0, so tool y is world y).
Only that component can be learned: a grasp pose moved across the jaws does not move the wheel in the hand
(the jaws centre it), so a shift across them leaves every deployed insertion off by the shift — the search
finds the hole (its retry spans ±1 mm across), the model's correction cannot."""
WHEEL_YAW_NOTE = """Wheels are laid at one yaw. A round wheel's yaw does not matter, but the simulator's does:
its bored band collides as a ring of 16 boxes whose outer surface is a 16-gon (``sim/collision.py``), and a
jaw pushing a polygon across the table turns it onto a face. Laid at random yaws, a 1.5–2 mm push along the
stroke moved the wheel along the fingers by 0.146 mm (σ, 10 dev grasps); laid face-on, by 0.004 mm."""
NOSLIP_ITERATIONS = 5
"""MuJoCo's no-slip passes in this cell: without them the wheel crept along the fingers by −0.035…+0.018 mm
during a search (dev measurement), noise in ε_placing as large as the signal on that axis."""


@dataclass(frozen=True)
class InhandRunConfig:
    """A seed 003 run.

    Attributes:
        cycles: cycles to run [-]. seed: draws the wheels' places, the robot's mastering offsets, the noise.
        drift_at: the cycle at which the drift happens (None: never); drift: ``camera`` (the mount knocked
            by :data:`CAMERA_KNOCK`) or ``station`` (shifted by :data:`STATION_SHIFT_M`).
        pick_centre, pick_half: the pick area's centre and half sizes (x, y) [m].
        station: where the body is clamped (x, y) [m].
        mastering_sigma_deg: the robot's mastering offsets, σ per joint [deg] (0: an exact robot).
        thresholds: Figure 3's T_score and T_datadrift. automl: the fit's settings.
        stale_after: deployed misses in a row that restart the training set [-].
        transfer: after a restart, deploy the model from before it plus an offset fit to the new samples
            while it meets T_score on them (:mod:`jigless.learning.inhand_transfer`; False: the paper's
            way, a model trained on the new samples alone).
        worker: the trainer's worker (``process`` or ``thread``); wait_for_training: drain the trainer after
            each sample (a reproducible run; cycles then wait for training, which the paper's does not).
    """

    cycles: int = 100
    seed: int = 0
    drift_at: int | None = None
    drift: DriftKind = "camera"
    pick_centre: tuple[float, float] = (0.45, -0.16)
    pick_half: tuple[float, float] = (0.06, 0.05)
    station: tuple[float, float] = (0.50, 0.10)
    mastering_sigma_deg: float = 0.05
    thresholds: Thresholds = field(default_factory=Thresholds)
    automl: AutoMLConfig = field(default_factory=AutoMLConfig)
    stale_after: int = 2
    transfer: bool = True
    worker: Literal["process", "thread"] = "process"
    wait_for_training: bool = False

    def __post_init__(self) -> None:
        if self.cycles < 1:
            raise ConfigError(f"cycles must be ≥ 1, got {self.cycles}")
        if self.drift not in ("camera", "station"):
            raise ConfigError(f"drift must be 'camera' or 'station', got {self.drift!r}")
        if self.drift_at is not None and not 0 <= self.drift_at < self.cycles:
            raise ConfigError(f"drift_at must lie in [0, {self.cycles}), got {self.drift_at}")
        if not 0.0 <= self.mastering_sigma_deg <= 0.2:
            raise ConfigError(f"mastering_sigma_deg must lie in [0, 0.2], got {self.mastering_sigma_deg}")
        if self.stale_after < 1:
            raise ConfigError("stale_after must be ≥ 1")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> InhandRunConfig:
        """The configuration :meth:`to_dict` wrote (read back from JSON: lists become tuples again)."""
        d = dict(d)
        th, am = dict(d.pop("thresholds")), dict(d.pop("automl"))
        for key in ("pick_centre", "pick_half", "station"):
            d[key] = tuple(float(v) for v in d[key])
        th["r2_axes"] = tuple(th["r2_axes"])
        am["estimators"] = tuple(am["estimators"])
        return cls(**d, thresholds=Thresholds(**th), automl=AutoMLConfig(**am))


@dataclass
class InhandCellSetup:
    """The built cell: the world side (``toycar``, ``rig``) for the bench, the skill side (``camera``,
    ``plan``) for the cycles, and the calibration's figures."""

    toycar: ToycarCell
    rig: EyeInHandRig
    camera: EyeInHand
    plan: PickPlan
    calibration: dict[str, Any]

    def apply_drift(self, kind: DriftKind) -> None:
        """The drift scenario's knock, between cycles: the camera mount by :data:`CAMERA_KNOCK` or the
        station by :data:`STATION_SHIFT_M`."""
        if kind == "camera":
            self.rig.set_mount(self.rig.config.mount @ CAMERA_KNOCK)
        else:
            self.toycar.shift_station(STATION_SHIFT_M)

    def close(self) -> None:
        self.rig.close()
        self.toycar.close()


def cell_config(config: InhandRunConfig) -> CellConfig:
    """The seed 003 cell: the iiwa with the PGC, physics at 1 kHz, mastering offsets drawn from the seed."""
    offsets: tuple[float, ...] = ()
    if config.mastering_sigma_deg > 0:
        rng = np.random.default_rng([config.seed, 3])
        offsets = draw_mastering_offsets("kuka-iiwa14", math.radians(config.mastering_sigma_deg), rng)
    return CellConfig(
        robot="kuka-iiwa14",
        gripper=GripperConfig.of("pgc-140-50"),
        control=ControlConfig(
            timestep_s=0.001, control_substeps=10, impratio=100.0, noslip_iterations=NOSLIP_ITERATIONS
        ),
        mastering_offsets_rad=offsets,
    )


def build_setup(config: InhandRunConfig, workdir: Path) -> InhandCellSetup:
    """Build the cell, calibrate the camera with the robot, teach the hole pose."""
    product = read_step(export_sample("toycar", workdir / "toycar.step"))
    plan = analyze(product)
    toycar = ToycarCell(product, plan, cell_config(config), config.station)
    wheel = product.part(plan.steps[1].part)
    joint = plan.steps[1].joint
    disc = DiscSpec(radius_m=0.5 * wheel.size[0], height_m=wheel.size[2], bore_radius_m=joint.hole_radius)
    rig = EyeInHandRig(board=BOARD, disc=disc, slots=2)
    camera = EyeInHand(
        toycar.cell,
        rig,
        TableScene(board=BOARD_AT),
        np.random.default_rng([config.seed, 4]),
        true_pose=lambda: true_tcp_pose(toycar.world),
    )
    toycar.lay_wheel((0.25, -0.40))  # out of the board's way
    views = CalibrationPlan(board=BOARD, board_at=BOARD_TAUGHT)
    cal = calibrate(camera, views, np.random.default_rng([config.seed, 5]))
    figures = calibration_figures(cal, rig.config.mount).to_dict()
    camera.set_scene(toycar.scene)
    body = product.part(plan.base)
    grasp_z = gripper_model("pgc-140-50").pad_half[2] + 0.001
    lift = 0.03
    stub_top = float(body.size[2])
    taught = toycar.teach(stub_top - joint.depth + grasp_z)  # the TCP of a seated wheel
    pick = PickPlan(
        intrinsics=cal.intrinsics,
        camera_in_tool=cal.camera_in_tool,
        wheel=WheelSpec(0.5 * wheel.size[0], wheel.size[2]),
        pick_centre=config.pick_centre,
        p_taught=taught,
        stub_top_z_m=stub_top,
        stub_d_m=2.0 * joint.shaft_radius,
        bore_d_m=2.0 * joint.hole_radius,
        depth_m=joint.depth,
        grasp_tcp_z_m=grasp_z,
        wheel_mass_kg=float(wheel.mass),
        lift_m=lift,
    )
    return InhandCellSetup(toycar, rig, camera, pick, figures)
