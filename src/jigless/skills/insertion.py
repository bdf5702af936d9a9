"""Force-guided shaft–hole insertion strategies, behind the oracle wall (seed 001 §4; seed 003 §4.1).

A strategy sees what a real cell sees: the wrist wrench (gravity-compensated, tool frame), the TCP pose from
the kinematics, the wrist camera, and what CAD and the cell layout say (:class:`InsertionTask`). It does not
know where the block really stands (up to centimetres off its nominal place) nor how the shaft sits in the
jaws (tilted about the jaws' closing axis by up to 8°, and a little higher or lower than commanded).

Every strategy shares a preparation:

1. *localise*: the block's top face in one wrist-camera depth image; its centre is the hole axis.
2. *tilt touch*: the shaft's rim is touched on the flat top face beside the hole; the contact height and the
   centre of pressure of the contact wrench give the shaft's tilt in the jaws and its protrusion below the
   TCP (:func:`tilt_from_touch`), and the tool is turned so that the shaft hangs plumb.
3. seed 001 Steps 1–2: a prepared point above the hole, the F/T sensor zeroed.

They differ in how they enter the hole:

- ``straight``: push down at the hole estimate under lateral admittance (the baseline).
- ``spiral``: touch down; if the shaft did not drop, follow an Archimedean spiral pressing until it does.
- ``lissajous``: the same along a Lissajous curve, in impedance mode (seed 003 Figure 8).
- ``jamming``: seed 001 Steps 3–5: descend until the axial reading exceeds F_Z; translate along the
  resultant lateral contact force (an admittance gives way to it) holding N_Z > F_Z until bidirectional
  jamming — the lateral moment changes by more than ΔM_X,Y between control steps, or the pushed shaft stalls —
  record the depth h′, compute the axis angle α from the two-point contact relation behind equation (15),
  stand the shaft up along the jam curve of equation (15), and insert under admittance until h > h_z.

Why the tilt touch, which the paper does not have: without it, Step 4 needs the direction in which the tilted
shaft must slide to reach its two-point jam, and neither the lateral force (friction-dominated on a face:
< 0.1 N against 8 N axial) nor the centre of pressure of MuJoCo's face contacts gave it reliably in this cell
(measured cosines to the true direction from −1 to 0.7). With the tilt corrected first, a residual jam is
what Steps 4–5 resolve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError
from jigless.pose import Pose, axis_angle_quat, quat_mul
from jigless.sim.cell import Cell, MotionResult, tool_down
from jigless.sim.controllers import Admittance
from jigless.skills.jamming import jam_angle, jam_increments
from jigless.skills.localize import locate
from jigless.skills.search import lissajous, spiral

STRATEGIES = ("straight", "spiral", "lissajous", "jamming")
LOOK_RADIUS_M = 0.06
"""The camera looks for the block's top face this far around its nominal place [m]."""
SAFE_CLEARANCE_M = 0.015
"""Free moves keep the shaft's bottom this far above the entry face while travelling [m]."""


@dataclass(frozen=True)
class InsertionTask:
    """What an insertion skill knows (CAD, the cell layout and its own grasp command).

    Attributes:
        hole_xy: the nominal hole axis (x, y) [m], world — where the layout puts it, not where it is.
        surface_z: height of the hole's entry face [m], world (table height + block height from CAD).
        hole_d, shaft_d: diameters [m] (CAD); depth_m: assembly depth [m] (CAD).
        grasp_from_bottom_m: commanded TCP height above the shaft's bottom face [m].
        yaw_rad: tool yaw [rad] of the grasp (the jaws close along the tool x axis).
        face_radius_m: outer radius of the holed part's top face (CAD) [m], for localising it.
        chamfer_m: radial size of the hole's entry chamfer (CAD) [m]; 0 for a sharp edge.
    """

    hole_xy: tuple[float, float]
    surface_z: float
    hole_d: float
    shaft_d: float
    depth_m: float
    grasp_from_bottom_m: float
    yaw_rad: float
    face_radius_m: float = 0.04
    chamfer_m: float = 0.0


@dataclass(frozen=True)
class InsertionParams:
    """Thresholds and gains of the strategies (seed 001 Table 1 names in brackets).

    Attributes:
        approach_speed_mps: descent speed to first contact [m/s] (Δh per second).
        contact_force_n: F_Z, the axial reading that means contact [N].
        push_force_n: the axial force held while searching or translating (N_Z > F_Z) [N].
        lateral_speed_mps: speed of searches and of the Step-4 translation [m/s].
        unjam_step_deg: the jamming strategy stands the shaft up along the jam curve in steps of this [deg].
        translate_s: longest Step-4 translation [s]; jam_min_depth_m: a jam counts only with the shaft at
            least this deep [m]; stall_m, stall_s: the shaft is also jammed when, pushed, it sinks less than
            stall_m [m] in stall_s [s]; engaged_m: deeper than this without a jam, the shaft is aligned [m];
            residual_tilt_deg: the largest tilt left after a tilt touch [deg] — a jam that implies more is
            friction, not tilt, and is pushed through.
        jam_moment_change_nm: ΔM_X,Y, the change of the lateral moment between control steps that marks
            a bidirectional jam [N·m].
        drop_m: the shaft counts as in the hole once its bottom is this far below the entry face [m].
        done_fraction: h_z = done_fraction × assembly depth [-].
        insert_push_n: axial force of the final insertion [N]; insert_stiffness: axial stiffness then [N/m].
        lateral_stiffness: translational stiffness of the impedance in searches [N/m].
        admittance_damping: damping of the lateral admittance while inserting [N·s/m].
        force_limit_n: a contact force above this ends the trial as a failure [N] (seed 001 §5: 50 N).
        timeout_s: the whole strategy's time budget [s], simulated.
        spiral_pitch_m: distance between spiral turns [m]; search_radius_m: extent of searches [m].
        lissajous_freq: the Lissajous frequencies (a, b), coprime.
        free_speed_mps: TCP speed of moves out of contact [m/s].
        insert_speed_mps: reference speed of the final insertion [m/s]; insert_rot_stiffness: rotational
            stiffness then [N·m/rad] (low, so that a residual tilt complies with the bore);
            gentle_push_n, gentle_rot_stiffness: push [N] and rotational stiffness [N·m/rad] of the final
            insertion into a hole whose CAD chamfer is under sharp_below_m [m] (measured on the chamferless
            0.21 mm hole, jamming strategy: 5 N / 10 N·m/rad 9 of 12, 2 N / 4 N·m/rad 15 of 16; on the
            chamfered one they cost 1.7 s a trial, so they are kept for sharp edges).
        localise: find the hole with the wrist camera first (else trust the nominal layout);
            look_standoff_m: camera height above the face for the first look [m]; look_refine: further,
            centred looks.
        tilt_touch: touch the shaft's rim on the top face beside the hole first and correct its tilt.
        touch_force_n: axial force at which contacts are read [N]; press_rot_stiffness: rotational stiffness
            while reading [N·m/rad] (low, so the shaft's face settles on its support and the centre of
            pressure shows the support, not a residual tilt); press_s: how long a reading presses [s].
    """

    approach_speed_mps: float = 0.002
    contact_force_n: float = 3.0
    push_force_n: float = 6.0
    lateral_speed_mps: float = 0.01
    unjam_step_deg: float = 0.5
    translate_s: float = 2.0
    jam_min_depth_m: float = 0.0015
    stall_m: float = 0.0001
    stall_s: float = 0.3
    engaged_m: float = 0.006
    residual_tilt_deg: float = 1.0
    jam_moment_change_nm: float = 0.05
    drop_m: float = 0.0006
    done_fraction: float = 0.98
    insert_push_n: float = 5.0
    insert_stiffness: float = 200.0
    lateral_stiffness: float = 1500.0
    admittance_damping: float = 150.0
    force_limit_n: float = 50.0
    timeout_s: float = 30.0
    spiral_pitch_m: float = 0.0015
    search_radius_m: float = 0.018
    lissajous_freq: tuple[int, int] = (9, 8)
    free_speed_mps: float = 0.25
    insert_speed_mps: float = 0.005
    insert_rot_stiffness: float = 10.0
    gentle_push_n: float = 2.0
    gentle_rot_stiffness: float = 4.0
    sharp_below_m: float = 0.0002
    localise: bool = True
    look_standoff_m: float = 0.18
    look_refine: int = 0
    tilt_touch: bool = True
    touch_force_n: float = 5.0
    press_rot_stiffness: float = 2.0
    press_s: float = 0.3

    def __post_init__(self) -> None:
        if self.push_force_n <= self.contact_force_n:
            raise ConfigError("push_force_n must exceed contact_force_n (N_Z > F_Z while translating)")
        if not 0.0 < self.done_fraction <= 1.0:
            raise ConfigError(f"done_fraction must lie in (0, 1], got {self.done_fraction}")
        if self.force_limit_n <= max(self.insert_push_n, self.gentle_push_n):
            raise ConfigError("force_limit_n must exceed insert_push_n and gentle_push_n")


@dataclass(frozen=True)
class InsertionOutcome:
    """claimed: the skill's own verdict (depth h > h_z reached); duration_s: simulated [s]; max_force_n:
    the largest contact force [N]; aborted: the force limit ended it; info: estimates (tilt, h′, α, …)."""

    claimed: bool
    duration_s: float
    max_force_n: float
    aborted: bool
    info: dict[str, Any] = field(default_factory=dict)


class _ForceLimit(Exception):
    pass


class _Run:
    """One strategy execution: the shaft model (tilt-corrected orientation, protrusion), the time budget,
    the force record."""

    def __init__(self, cell: Cell, task: InsertionTask, p: InsertionParams) -> None:
        self.cell, self.task, self.p = cell, task, p
        self.t0 = cell.time
        self.max_force = 0.0
        self.quat = np.asarray(tool_down(task.yaw_rad))
        self.g = task.grasp_from_bottom_m
        self.info: dict[str, Any] = {}
        self.hole = np.asarray(task.hole_xy, dtype=float)
        self._phase: str | None = None
        self._phase_t0 = cell.time

    # ---- bookkeeping ---------------------------------------------------------------------------------
    def left(self) -> float:
        return self.p.timeout_s - (self.cell.time - self.t0)

    def phase(self, name: str) -> None:
        """Start timing phase ``name``: its simulated duration [s] and peak force [N] go into ``info``."""
        now = self.cell.time
        if self._phase is not None:
            self.info[f"t_{self._phase}_s"] = round(now - self._phase_t0, 4)
        self._phase, self._phase_t0 = name, now

    def note(self, r: MotionResult) -> MotionResult:
        if self._phase is not None:
            key = f"f_{self._phase}_n"
            self.info[key] = round(max(self.info.get(key, 0.0), r.max_force_n), 3)
        self.max_force = max(self.max_force, r.max_force_n)
        if r.aborted:
            raise _ForceLimit
        return r

    def depth(self) -> float:
        """Depth of the shaft's bottom below the entry face [m], from the kinematics and the shaft model."""
        return self.depth_at(self.cell.tool_pose().p)

    def depth_at(self, tcp: NDArray[np.float64]) -> float:
        """The shaft bottom's depth below the entry face [m] with the TCP at ``tcp`` [m]."""
        return float(self.task.surface_z - (tcp[2] - self.g))

    def lateral_admittance(self) -> Admittance:
        """An admittance that yields sideways only (the insertion axis stays force-controlled)."""
        adm = Admittance(mass=0.5, damping=self.p.admittance_damping, stiffness=0.0)
        adm.axes[:] = (1.0, 1.0, 0.0)
        return adm

    def tcp_at(self, xy: NDArray[np.float64] | tuple[float, float], bottom_z: float) -> Pose:
        return Pose.from_arrays((float(xy[0]), float(xy[1]), bottom_z + self.g), self.quat)

    # ---- motions -------------------------------------------------------------------------------------
    def compliant(self, goal: Pose, **kw: Any) -> MotionResult:
        kw.setdefault("force_limit_n", self.p.force_limit_n)
        kw["timeout_s"] = min(kw.get("timeout_s", 3.0), max(self.left(), 0.0))
        return self.note(self.cell.move_compliant(goal, **kw))

    def free_move(self, goal: Pose) -> None:
        """Out of contact: up to a safe height, across, down to ``goal`` (the path planner knows the
        fixed cell, not the parts, so the shaft is kept above the block while travelling)."""
        here = self.cell.tool_pose()
        safe = self.task.surface_z + self.g + SAFE_CLEARANCE_M
        v = self.p.free_speed_mps
        if here.p[2] < safe - 1e-4:
            self.note(self.cell.move_linear(Pose.from_arrays((here.p[0], here.p[1], safe), self.quat), v))
        if goal.p[2] < safe - 1e-4:
            self.note(self.cell.move_linear(Pose.from_arrays((goal.p[0], goal.p[1], safe), goal.q), v))
        self.note(self.cell.move_linear(goal, v))

    def touch_down(self, xy: NDArray[np.float64] | tuple[float, float], face_z: float) -> bool:
        """Steps 1–3: a prepared point 3 mm above ``face_z`` over ``xy``, the sensor zeroed, then a slow
        descent until the axial reading exceeds F_Z. Returns whether contact was made."""
        p = self.p
        self.free_move(self.tcp_at(xy, face_z + 0.003))
        self.cell.wait(0.05)
        self.cell.zero_wrench()
        f_z = p.contact_force_n
        self.note(self.cell.move_linear(self.tcp_at(xy, face_z + 0.001), 0.02))
        r = self.compliant(
            self.tcp_at(xy, face_z - 0.003),
            speed_mps=p.approach_speed_mps,
            timeout_s=0.5,
            guard=lambda w, _x: -w[2] > f_z,
        )
        return r.stopped

    def press_wrench(self, seconds: float = 0.1) -> NDArray[np.float64]:
        """Hold the axial push and return the mean tool-frame wrench over ``seconds`` [s]."""
        trace: list[NDArray[np.float64]] = []
        here = self.cell.tool_pose().p
        self.compliant(
            Pose.from_arrays(here, self.quat),
            force=(0.0, 0.0, -self.p.touch_force_n),
            stiffness=(_k3(self.p.lateral_stiffness, 0.0), self.p.press_rot_stiffness),
            timeout_s=seconds,
            stop_tol_m=0.0,
            trace=trace,
        )
        rows = np.array(trace[len(trace) // 2 :])
        return rows[:, 4:10].mean(axis=0)

    # ---- the shared preparation: tilt touch ----------------------------------------------------------
    def tilt_touch(self) -> None:
        """Touch the shaft's rim on the holed part's flat top face, beside the hole along the jaws' axis (a
        tilt about that axis moves the rim only across it, so the touch stays on the face), and read its
        tilt and protrusion (:func:`tilt_from_touch`); then turn the tool so that the shaft hangs plumb."""
        t = self.task
        jaw = Pose.from_arrays((0.0, 0.0, 0.0), self.quat).rotation[:2, 0]
        spot = self.hole + 0.5 * (t.face_radius_m + 0.5 * t.hole_d) * jaw / float(np.linalg.norm(jaw))
        if not self.touch_down(spot, t.surface_z):
            self.info["tilt_touch"] = "no contact"
            return
        w = self.press_wrench()
        z_c = self.cell.tool_pose().p[2] - t.surface_z
        phi, g = tilt_from_touch(w, z_c, 0.5 * t.shaft_d)
        self.info["tilt_est_deg"] = math.degrees(phi)
        self.info["protrusion_est_m"] = g
        self.g = g
        self.quat = quat_mul(self.quat, axis_angle_quat((1.0, 0.0, 0.0), phi))
        self.note(
            self.cell.move_linear(self.tcp_at(spot, t.surface_z + SAFE_CLEARANCE_M), self.p.free_speed_mps)
        )

    # ---- the shared preparation: where the hole is ---------------------------------------------------
    def localise(self) -> None:
        """Find the hole's axis as the centre of the block's top face in the wrist camera's depth image (two
        looks: wide, then centred), starting at the nominal place. The shaft is carried high meanwhile."""
        t = self.task
        est = locate(
            self.cell,
            t.surface_z,
            t.hole_xy,
            LOOK_RADIUS_M,
            t.face_radius_m,
            refine=self.p.look_refine,
            yaw=t.yaw_rad,
            standoff_m=self.p.look_standoff_m,
        )
        if est is not None:
            self.hole = np.array(est)
            self.info["hole_est_xy"] = (round(est[0], 6), round(est[1], 6))
        else:
            self.info["hole_est_xy"] = None

    # ---- the final push ------------------------------------------------------------------------------
    def insert_gains(self) -> tuple[float, float]:
        """(push [N], rotational stiffness [N·m/rad]) for driving the shaft into this hole: the gentle pair
        for a chamferless hole (CAD), where a sharp edge wedges a shaft that a chamfer would guide."""
        p = self.p
        if self.task.chamfer_m < p.sharp_below_m:
            return p.gentle_push_n, p.gentle_rot_stiffness
        return p.insert_push_n, p.insert_rot_stiffness

    def insert(self, xy: NDArray[np.float64]) -> bool:
        """Push down under lateral admittance until the depth exceeds h_z (condition 3), with
        :meth:`insert_gains`."""
        self.phase("insert")
        p, t = self.p, self.task
        h_z = p.done_fraction * t.depth_m
        push, k_rot = self.insert_gains()
        r = self.compliant(
            self.tcp_at(xy, t.surface_z - t.depth_m - 0.002),
            force=(0.0, 0.0, -push),
            speed_mps=p.insert_speed_mps,
            stiffness=(_k3(p.lateral_stiffness, p.insert_stiffness), k_rot),
            admittance=self.lateral_admittance(),
            timeout_s=self.left(),
            stop_tol_m=0.0,
            guard=lambda _w, x: self.depth_at(x) > h_z,
        )
        return r.stopped

    def press_along(self, path: NDArray[np.float64], stop_depth: float) -> bool:
        """Follow ``path`` ((x, y) [m] points) at the entry face, pressing with N_Z, until the shaft drops
        ``stop_depth`` [m] below the face."""
        p = self.p
        z = self.cell.tool_pose().p[2]
        pts = np.column_stack([path, np.full(len(path), z)])
        r = self.compliant(
            Pose.from_arrays(pts[-1], self.quat),
            path=pts,
            force=(0.0, 0.0, -p.push_force_n),
            speed_mps=p.lateral_speed_mps,
            stiffness=(_k3(p.lateral_stiffness, 0.0), 60.0),
            timeout_s=0.2,
            guard=lambda _w, x: self.depth_at(x) > stop_depth,
        )
        return r.stopped


def _k3(lateral: float, axial: float) -> tuple[float, float, float]:
    return (lateral, lateral, axial)


def tilt_from_touch(wrench: NDArray[np.float64], height_m: float, radius_m: float) -> tuple[float, float]:
    """The shaft's tilt about the tool x axis [rad] and its protrusion below the TCP [m], from a touch of
    its rim on a flat surface ``height_m`` [m] below the TCP.

    The lowest rim point carries the contact; the wrench (tool frame: force, torque about the TCP) puts it
    at y_c = (M_x + z_c·F_y) / F_z. With the shaft's bottom centre at g·(0, sin φ, cos φ) in the tool frame
    (tool z down) and the rim point r away from it, (z_c, y_c) is the vector (g, ∓r) turned by φ, so
    g = √(z_c² + y_c² − r²) and φ = −sign(y_c)·(atan2(r, g) − atan2(|y_c|, z_c)).
    """
    f, m = wrench[:3], wrench[3:]
    if f[2] >= 0:
        raise ValueError("no axial contact force in the touch")
    y_c = (m[0] + height_m * f[1]) / f[2]
    g2 = height_m * height_m + y_c * y_c - radius_m * radius_m
    g = math.sqrt(max(g2, 1e-12))
    phi = -math.copysign(1.0, y_c) * (math.atan2(radius_m, g) - math.atan2(abs(y_c), height_m))
    return phi, g


def run_strategy(name: str, cell: Cell, task: InsertionTask, params: InsertionParams) -> InsertionOutcome:
    """Run insertion strategy ``name`` (one of :data:`STRATEGIES`); never raises for a failed insertion."""
    if name not in STRATEGIES:
        raise ConfigError(f"unknown insertion strategy {name!r}; valid: {', '.join(STRATEGIES)}")
    run = _Run(cell, task, params)
    ok = aborted = False
    try:
        if params.localise:
            run.phase("localise")
            run.localise()
        if params.tilt_touch:
            run.phase("tilt_touch")
            run.tilt_touch()
        run.phase("find")
        ok = _STRATEGY[name](run)
    except _ForceLimit:
        aborted = True
    run.phase("end")
    # let go of the contact: the arm holds where it is
    cell.wait(0.02)
    return InsertionOutcome(ok and not aborted, cell.time - run.t0, run.max_force, aborted, run.info)


def _straight(run: _Run) -> bool:
    t = run.task
    xy = run.hole
    run.free_move(run.tcp_at(xy, t.surface_z + 0.003))
    run.cell.zero_wrench()
    return run.insert(xy)


def _search(run: _Run, path: NDArray[np.float64]) -> bool:
    t, p = run.task, run.p
    xy = run.hole
    run.touch_down(xy, t.surface_z)
    if run.depth() <= p.drop_m:
        found = run.press_along(xy + path, p.drop_m)
        run.info["search_found"] = found
        if not found:
            return False
    here = run.cell.tool_pose().p[:2]
    return run.insert(here)


def _spiral(run: _Run) -> bool:
    p = run.p
    return _search(run, spiral(p.spiral_pitch_m, p.search_radius_m, 0.0005))


def _lissajous(run: _Run) -> bool:
    p = run.p
    a, b = p.lissajous_freq
    n = int(2 * math.pi * p.search_radius_m * max(a, b) / 0.0005)
    return _search(run, lissajous(p.search_radius_m, p.search_radius_m, a, b, n))


def _jamming(run: _Run) -> bool:
    """Seed 001 Steps 3–5: descend to axial contact (N_Z > F_Z); translate along the resultant lateral
    contact force — an admittance gives way to it — while holding N_Z > F_Z, until the lateral moment jumps
    by more than ΔM_X,Y (bidirectional jamming, condition 2) or the shaft is in; at a jam, the depth h′
    gives the axis angle α by the two-point contact relation, the shaft is stood up along the jam curve of
    equation (15), and the insertion goes on under admittance until the depth exceeds h_z."""
    t, p, cell = run.task, run.p, run.cell
    run.touch_down(run.hole, t.surface_z)  # Steps 1–3
    jam: list[float] = []
    jams = JamWatch(p, cell.control_dt)

    def watch(w: NDArray[np.float64], x: NDArray[np.float64]) -> bool:
        depth = run.depth_at(x)
        if jams.update(w, depth):
            jam.append(depth)  # condition 2
            return True
        return depth > p.engaged_m

    adm = run.lateral_admittance()
    here = cell.tool_pose().p
    run.compliant(  # Step 4
        Pose.from_arrays(here, run.quat),
        force=(0.0, 0.0, -p.push_force_n),
        stiffness=(_k3(p.lateral_stiffness, 0.0), run.insert_gains()[1]),
        admittance=adm,
        timeout_s=p.translate_s,
        stop_tol_m=0.0,
        guard=watch,
    )
    run.info["jammed"] = bool(jam)
    if jam:
        h1 = jam[0]
        run.info["h_prime_m"] = h1
        try:
            alpha = jam_angle(t.hole_d, t.shaft_d, h1)
        except ValueError:
            alpha = 0.0  # no two-point contact at that depth: the shaft is (nearly) aligned
        run.info["alpha_deg"] = math.degrees(alpha)
        # after a tilt touch only a small residual tilt is possible: a deeper-looking jam is friction
        bound = p.residual_tilt_deg if "tilt_est_deg" in run.info else 90.0
        if math.radians(p.unjam_step_deg) < alpha <= math.radians(bound):
            _stand_up(run, alpha)
    return run.insert(cell.tool_pose().p[:2])


class JamWatch:
    """Bidirectional-jamming detection on a stream of control-step samples (seed 001 condition 2): with the
    shaft deeper than ``jam_min_depth_m``, the lateral moment changes by more than ``jam_moment_change_nm``
    between samples, or the pushed shaft stalls (sinks less than ``stall_m`` in ``stall_s``)."""

    def __init__(self, p: InsertionParams, dt: float) -> None:
        self.dm, self.stall_m, self.min_depth = p.jam_moment_change_nm, p.stall_m, p.jam_min_depth_m
        self.window = max(1, round(p.stall_s / dt))
        self.prev: tuple[float, float] | None = None
        self.depths: list[float] = []

    def update(self, wrench: NDArray[np.float64], depth: float) -> bool:
        """Feed one sample (tool-frame wrench, depth [m]); True when it shows a jam."""
        m = (float(wrench[3]), float(wrench[4]))
        jump = self.prev is not None and math.hypot(m[0] - self.prev[0], m[1] - self.prev[1]) > self.dm
        self.prev = m
        self.depths.append(depth)
        stalled = len(self.depths) > self.window and depth - self.depths[-1 - self.window] < self.stall_m
        return (jump or stalled) and depth > self.min_depth


def jam_in_trace(
    trace: NDArray[np.float64], surface_z: float, protrusion_m: float, p: InsertionParams, dt: float
) -> int | None:
    """The first sample of a recorded compliant-move trace (rows: t, TCP x, y, z, tool wrench) at which the
    jamming strategy would detect a jam, or None."""
    watch = JamWatch(p, dt)
    for i, row in enumerate(trace):
        if watch.update(row[4:10], surface_z - (row[3] - protrusion_m)):
            return i
    return None


def _stand_up(run: _Run, alpha: float) -> None:
    """Turn a two-point-jammed shaft upright in steps, moving by equation (15)'s (Δh, Δl) each step under
    admittance; the sign comes from the jam's moment about the jaws' axis (the contacts push the shaft
    towards upright)."""
    p, t, cell = run.p, run.task, run.cell
    w = run.press_wrench(0.05)
    sign = math.copysign(1.0, w[3])
    lean = Pose.from_arrays((0.0, 0.0, 0.0), run.quat).rotation @ np.array([0.0, sign, 0.0])
    lean_xy = lean[:2] / max(float(np.linalg.norm(lean[:2])), 1e-9)
    steps = max(1, math.ceil(alpha / math.radians(p.unjam_step_deg)))
    adm = run.lateral_admittance()
    a_k = alpha
    for k in range(steps):
        a_next = alpha * (1.0 - (k + 1) / steps)
        dh, dl = jam_increments(
            t.hole_d, t.shaft_d, max(run.g - run.depth(), 0.0), a_k, max(a_next, 1e-4) - a_k
        )
        run.quat = quat_mul(run.quat, axis_angle_quat((1.0, 0.0, 0.0), sign * (a_k - a_next)))
        a_k = a_next
        here = cell.tool_pose().p
        goal = here + np.array([dl * lean_xy[0], dl * lean_xy[1], -abs(dh)])
        run.compliant(
            Pose.from_arrays(goal, run.quat),
            force=(0.0, 0.0, -p.push_force_n),
            speed_mps=p.lateral_speed_mps,
            stiffness=(_k3(p.lateral_stiffness, p.insert_stiffness), run.insert_gains()[1]),
            admittance=adm,
            timeout_s=0.05,
        )


_STRATEGY = {"straight": _straight, "spiral": _spiral, "lissajous": _lissajous, "jamming": _jamming}
