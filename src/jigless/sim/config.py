"""Cell configuration: nested dataclasses whose fields document their units."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

from jigless.errors import ConfigError
from jigless.sim.as_built import check_mastering_offsets
from jigless.sim.grippers import DEFAULT_GRIPPER, gripper_model
from jigless.sim.robots import RobotModel, robot


@dataclass(frozen=True)
class RandomizationConfig:
    """Trial-to-trial randomisation (seed 000 §IV.D).

    Attributes:
        displacement_m: largest displacement of the assembly base from the assembly area [m].
        displaced_fraction: fraction of trials in which the base is displaced [0, 1].
        feeder_jitter_m: largest offset of each part from its nominal feeder slot [m].
    """

    displacement_m: float = 0.05
    displaced_fraction: float = 0.8
    feeder_jitter_m: float = 0.003


@dataclass(frozen=True)
class GripperConfig:
    """The parallel gripper: a model from ``jigless.sim.grippers.GRIPPERS`` and its settings. The defaults
    are the Robotiq 2F-85-like gripper's; :meth:`of` gives another model's.

    Attributes:
        stroke_m: fully open jaw distance [m] (85 mm); must be the model's.
        grip_force_n: force limit of the jaws [N], within the model's range (the 2F-85's 20–235 N).
        pad_friction: friction of the finger pads [-].
        pad_torsion_m: torsional friction length of the pads [m] (≈ their contact patch's radius): what
            holds a part against turning about the jaws' closing axis (torque ≈ this × grip force per pad).
        kind: the gripper model, a name in ``jigless.sim.grippers.GRIPPERS`` (``"robotiq-2f85"``,
            ``"pgc-140-50"``).
        jaw_speed_mps: the speed setting of each jaw closing onto a part [m/s], up to the model's full
            speed (the 2F-85's 0.1 m/s).
    """

    stroke_m: float = 0.085
    grip_force_n: float = 60.0
    pad_friction: float = 1.2
    pad_torsion_m: float = 0.001
    kind: str = DEFAULT_GRIPPER
    jaw_speed_mps: float = 0.10

    def __post_init__(self) -> None:
        model = gripper_model(self.kind)  # an unknown name is an UnknownNameError listing the known grippers
        lo, hi = model.force_range_n
        if not lo <= self.grip_force_n <= hi:
            raise ConfigError(
                f"grip_force_n must lie in the {model.label}'s {lo:g}–{hi:g} N, got {self.grip_force_n}"
            )
        if abs(self.stroke_m - model.stroke_m) > 1e-9:
            raise ConfigError(
                f"stroke_m must be the {model.label}'s {model.stroke_m} m, got {self.stroke_m} "
                f"(GripperConfig.of({self.kind!r}) sets it)"
            )
        if not 0.0 < self.jaw_speed_mps <= model.jaw_speed_mps:
            raise ConfigError(
                f"jaw_speed_mps must lie in (0, {model.jaw_speed_mps:.4g}] m/s for the {model.label}, "
                f"got {self.jaw_speed_mps}"
            )

    @staticmethod
    def of(kind: str, grip_force_n: float | None = None) -> GripperConfig:
        """The gripper ``kind`` with its stroke, pad friction, torsion length and speed setting, gripping
        with ``grip_force_n`` [N] (default: the model's default force)."""
        m = gripper_model(kind)
        force = m.default_force_n if grip_force_n is None else grip_force_n
        return GripperConfig(m.stroke_m, force, m.pad_friction, m.pad_torsion_m, kind, m.contact_speed_mps)


@dataclass(frozen=True)
class CameraConfig:
    """The wrist depth camera (RealSense-like).

    Attributes:
        width_px, height_px: image size [px].
        fovy_deg: vertical field of view [deg].
        offset_m: camera position in the tool frame [m] (beside the fingers, looking along the tool axis).
        standoff_m: height of the camera above a target when the reach action frames it [m].
    """

    width_px: int = 224
    height_px: int = 224
    fovy_deg: float = 45.0
    offset_m: tuple[float, float, float] = (0.0, 0.07, -0.06)
    standoff_m: float = 0.16


MOTIONS = ("time_optimal", "quintic")
"""The Cell's motion profiles (``ControlConfig.motion``)."""


@dataclass(frozen=True)
class ControlConfig:
    """Physics and control rates, and controller gains (the joint PD gains are the robot's:
    ``jigless.sim.robots.RobotModel.kp``, ``kd``).

    Attributes:
        timestep_s: physics step [s].
        control_substeps: physics steps per control step [-].
        cart_stiffness: Cartesian impedance, translational [N/m] and rotational [N·m/rad].
        cart_damping_ratio: damping ratio of the Cartesian impedance [-].
        motion: the motion profile (``jigless.sim.joint_servo``): ``"time_optimal"`` (jerk-limited moves
            within the robot's joint limits, settled only where the next primitive needs it) or
            ``"quintic"`` (quintic blends at ``max_joint_speed``, every move settled; what configurations
            written before this field ran with).
        speed_fraction: the time-optimal profile's share of the robot's joint speed limits (acceleration
            × its square, jerk × its cube) [-].
        max_joint_speed: the quintic profile's peak joint speed [rad/s].
        free_speed_mps: the mean TCP speed of straight moves in free space (a lift off a part, a carry up),
            where the skill gives none [m/s].
        impratio: MuJoCo's friction-to-normal impedance ratio [-]: with elliptic cones, how little a held
            part creeps in the grasp under a sustained load (friction in MuJoCo is soft: at 10 a 0.5 N·m
            torque about the jaws' axis turns a gripped peg ≈ 0.9°/s, at 100 ≈ 0.15°/s).
        noslip_iterations: MuJoCo's no-slip post-solver iterations [-] (0: off). MuJoCo's friction is soft:
            a held part creeps under any sustained tangential load; the no-slip pass removes that creep
            (measured: a toy-car wheel held by the PGC slid 0.076 mm along the fingers over one transfer
            without it).
    """

    timestep_s: float = 0.002
    control_substeps: int = 5
    cart_stiffness: tuple[float, float] = (1500.0, 60.0)
    cart_damping_ratio: float = 1.0
    motion: str = "time_optimal"
    speed_fraction: float = 1.0
    max_joint_speed: float = 1.2
    free_speed_mps: float = 0.5
    impratio: float = 10.0
    noslip_iterations: int = 0


@dataclass(frozen=True)
class CellConfig:
    """A robot cell around a product.

    Attributes:
        assembly_area: centre of the assembly area on the table (x, y) [m]; the robot's base stands at the
            origin (offset by the robot model's ``base_pos``).
        feeder_origin: first feeder slot (x, y) [m]; further slots follow along +x.
        feeder_pitch_m: distance between feeder slots [m].
        table_friction: friction of the table top [-].
        robot: the arm, a name in ``jigless.sim.robots.ROBOTS`` (e.g. ``"ur5e"``, ``"kuka-iiwa14"``).
        mastering_offsets_rad: the robot as built: per arm joint (base to tip), how far the physical
            joint's zero lies from its encoder's zero [rad] (the physical angle is encoder + δ; each
            |δ| < 0.01 rad); empty: an exact robot. The controller's kinematics stay nominal, so the
            physical tool is off from the reported pose (``jigless.sim.as_built``).
    """

    assembly_area: tuple[float, float] = (0.50, 0.10)
    feeder_origin: tuple[float, float] = (0.36, -0.22)
    feeder_pitch_m: float = 0.10
    table_friction: float = 0.3
    robot: str = "ur5e"
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    gripper: GripperConfig = field(default_factory=GripperConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    mastering_offsets_rad: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        r = self.randomization
        if not 0.0 <= r.displaced_fraction <= 1.0:
            raise ConfigError(f"displaced_fraction must lie in [0, 1], got {r.displaced_fraction}")
        if r.displacement_m < 0 or r.displacement_m > 0.15:
            raise ConfigError(f"displacement_m must lie in [0, 0.15] m, got {r.displacement_m}")
        if self.control.timestep_s <= 0 or self.control.control_substeps < 1:
            raise ConfigError("timestep_s must be > 0 and control_substeps >= 1")
        if self.control.motion not in MOTIONS:
            raise ConfigError(f"unknown motion profile {self.control.motion!r}; valid: {', '.join(MOTIONS)}")
        if not 0.0 < self.control.free_speed_mps <= 1.0:
            raise ConfigError(f"free_speed_mps must lie in (0, 1] m/s, got {self.control.free_speed_mps}")
        if not 0.0 < self.control.speed_fraction <= 1.0:
            raise ConfigError(f"speed_fraction must lie in (0, 1], got {self.control.speed_fraction}")
        robot(self.robot)  # an unknown name is an UnknownNameError listing the known robots
        check_mastering_offsets(self.robot, self.mastering_offsets_rad)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> CellConfig:
        sub = {"randomization": RandomizationConfig, "gripper": GripperConfig, "camera": CameraConfig}
        kw: dict[str, Any] = {}
        for k, v in d.items():
            if k in sub:
                kw[k] = sub[k](**{kk: tuple(vv) if isinstance(vv, list) else vv for kk, vv in v.items()})
            elif k == "control":
                kw[k] = _control_from_dict(v, robot(str(d.get("robot", "ur5e"))))
            else:
                kw[k] = tuple(v) if isinstance(v, list) else v
        return CellConfig(**kw)


def _control_from_dict(d: dict[str, Any], arm: RobotModel) -> ControlConfig:
    """A ControlConfig from its dict. A configuration written before the joint gains moved to the robot
    model carries ``joint_kp``/``joint_kd``: accepted when they are the robot's own gains; one written
    before the motion profiles ran with the quintic one."""
    kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    if "motion" not in kw:
        kw.update(asdict(profile_control("quintic", ControlConfig(**kw))))
    for key, own in (("joint_kp", arm.kp), ("joint_kd", arm.kd)):
        if key in kw and tuple(float(g) for g in kw.pop(key)) != own:
            raise ConfigError(f"{key} differs from the {arm.name}'s gains {own}: gains are the robot model's")
    return ControlConfig(**kw)


def profile_control(motion: str, base: ControlConfig | None = None) -> ControlConfig:
    """``base`` (default: the defaults) under the motion profile ``motion``: ``"quintic"`` also moves free
    lifts at the first profile's 0.25 m/s."""
    base = base or ControlConfig()
    if motion == "quintic":
        return replace(base, motion="quintic", free_speed_mps=0.25)
    return replace(base, motion=motion)


def precision_cell() -> CellConfig:
    """The precision insertion cell of seed 001: physics at 1 kHz (10 physics steps a 100 Hz control step)."""
    return CellConfig(control=ControlConfig(timestep_s=0.001, control_substeps=10))


def stiff_cell() -> CellConfig:
    """The position-controlled insertion cell of seed 004 (an industrial arm driven by set-points).

    Physics and the Cartesian set-point servo run at 1 kHz, which keeps a stiff impedance (100 kN/m) stable:
    at the precision cell's 100 Hz one above ≈ 3 kN/m oscillates, at 500 Hz one above ≈ 60 kN/m. The friction
    impedance ratio is 100, and the jaws grip with 200 N (the 2F-85 gives up to 235 N) over a 15 mm torsion
    length (the pad's line contact along a peg), so that a peg pushed sideways at its tip by tens of newtons
    neither turns nor creeps in them, as in a rigid industrial gripper.
    """
    return CellConfig(
        control=ControlConfig(timestep_s=0.001, control_substeps=1, impratio=100.0),
        gripper=GripperConfig(grip_force_n=200.0, pad_torsion_m=0.015),
    )
