"""One strategy execution (:class:`Run`): the model of the held shaft (tilt-corrected orientation, protrusion
below the TCP), the time budget, the force record, and the motions every strategy is made of — free moves,
the guarded touch-down (seed 001 Steps 1–3), the pressed search along a path, the final insertion under
lateral admittance. :func:`press_along` is the pressing motion along a path, shared with the CAD-guided
place's stall search."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from jigless.pose import Pose, tool_down
from jigless.sim.cell import Cell, Guard, MotionResult
from jigless.sim.controllers import Admittance
from jigless.skills.insertion.task import InsertionParams, InsertionTask

SAFE_CLEARANCE_M = 0.015
"""Free moves keep the shaft's bottom this far above the entry face while travelling [m]."""

Stiffness = tuple[tuple[float, float, float], float]
"""Per-axis translational [N/m] and rotational [N·m/rad] stiffness of a compliant move."""


class ForceLimit(Exception):
    """A contact force above the strategy's limit ended a motion (the run is aborted)."""


def k3(lateral: float, axial: float) -> tuple[float, float, float]:
    """Per-axis stiffness (x, y lateral, z axial) [N/m]."""
    return (lateral, lateral, axial)


def press_along(
    cell: Cell,
    path_xy: NDArray[np.float64],
    quat: NDArray[np.float64] | tuple[float, float, float, float],
    push_n: float,
    speed_mps: float,
    stiffness: Stiffness,
    timeout_s: float,
    guard: Guard,
    force_limit_n: float | None = None,
) -> MotionResult:
    """Slide the held part along ``path_xy`` ((x, y) TCP points [m], world) at the TCP's present height,
    pressing it down with ``push_n`` [N] on top of the impedance ``stiffness`` (none along z: the push alone
    presses), at ``speed_mps``, until ``guard`` (typically: the part dropped) or ``timeout_s`` [s] after the
    path's end. The search motion of the spiral and Lissajous strategies and of the CAD-guided place."""
    z = cell.tool_pose().p[2]
    pts = np.column_stack([path_xy, np.full(len(path_xy), z)])
    return cell.move_compliant(
        Pose.from_arrays(pts[-1], quat),
        path=pts,
        force=(0.0, 0.0, -push_n),
        speed_mps=speed_mps,
        stiffness=stiffness,
        timeout_s=timeout_s,
        guard=guard,
        force_limit_n=force_limit_n,
    )


class Run:
    """One strategy execution: the shaft model (tilt-corrected orientation ``quat``, protrusion ``g`` below
    the TCP), the hole estimate, the time budget, the force record and the phase timings in ``info``."""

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
        for name in ("contact_force_n", "push_force_n", "force_limit_n", "jam_moment_change_nm"):
            cell.annotate(name, getattr(p, name))  # what a replay's force panel draws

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
        """Record a motion's peak force; raise :class:`ForceLimit` if it was aborted by the limit."""
        if self._phase is not None:
            key = f"f_{self._phase}_n"
            self.info[key] = round(max(self.info.get(key, 0.0), r.max_force_n), 3)
        self.max_force = max(self.max_force, r.max_force_n)
        if r.aborted:
            raise ForceLimit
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
        """The TCP pose that puts the shaft's bottom centre at (``xy``, ``bottom_z``) [m]."""
        return Pose.from_arrays((float(xy[0]), float(xy[1]), bottom_z + self.g), self.quat)

    # ---- motions -------------------------------------------------------------------------------------
    def compliant(self, goal: Pose, **kw: Any) -> MotionResult:
        """``Cell.move_compliant`` within the force limit and the time left."""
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
            stiffness=(k3(self.p.lateral_stiffness, 0.0), self.p.press_rot_stiffness),
            timeout_s=seconds,
            stop_tol_m=0.0,
            trace=trace,
        )
        rows = np.array(trace[len(trace) // 2 :])
        return rows[:, 4:10].mean(axis=0)

    def press_along(self, path: NDArray[np.float64], stop_depth: float) -> bool:
        """Follow ``path`` ((x, y) [m] points) at the entry face, pressing with N_Z (:func:`press_along`),
        until the shaft drops ``stop_depth`` [m] below the face."""
        p = self.p
        r = press_along(
            self.cell,
            path,
            self.quat,
            p.push_force_n,
            p.lateral_speed_mps,
            (k3(p.lateral_stiffness, 0.0), 60.0),
            min(0.2, max(self.left(), 0.0)),
            lambda _w, x: self.depth_at(x) > stop_depth,
            p.force_limit_n,
        )
        return self.note(r).stopped

    def search(self, path: NDArray[np.float64]) -> bool:
        """Touch down at the hole estimate; if the shaft did not drop into the hole, follow ``path``
        (offsets [m] from the estimate) pressing until it does; then insert from where it went in."""
        t, p = self.task, self.p
        xy = self.hole
        self.touch_down(xy, t.surface_z)
        if self.depth() <= p.drop_m:
            with self.cell.phase("search"):
                found = self.press_along(xy + path, p.drop_m)
            self.info["search_found"] = found
            if not found:
                return False
        here = self.cell.tool_pose().p[:2]
        return self.insert(here)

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
            stiffness=(k3(p.lateral_stiffness, p.insert_stiffness), k_rot),
            admittance=self.lateral_admittance(),
            timeout_s=self.left(),
            stop_tol_m=0.0,
            guard=lambda _w, x: self.depth_at(x) > h_z,
        )
        return r.stopped
