"""The Cell's motion profiles: time-optimal jerk-limited transfers within the robot's limits, settled where
the next primitive needs it, pushes that end where they have done what they can; and the quintic profile
of configurations written before."""

import json
from dataclasses import replace

import numpy as np
import pytest

from jigless.errors import ConfigError
from jigless.planning.trajectory import JointLimits, jerk_limited
from jigless.pose import Pose, tool_down
from jigless.sim.cell import Cell
from jigless.sim.config import CellConfig, ControlConfig
from jigless.sim.joint_servo import PASS_TOL_RAD, STILL_SPEED_RADPS
from jigless.sim.robots import ROBOTS
from jigless.sim.world import build_world

DT = 0.01


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_jerk_limited_moves_stay_within_the_robots_limits_on_the_straight_segment(name):
    limits = ROBOTS[name].limits
    rng = np.random.default_rng(3)
    for _ in range(10):
        q0 = rng.uniform(-1.0, 1.0, limits.velocity.size)
        q1 = q0 + rng.uniform(-1.5, 1.5, q0.size)
        pos, vel, acc = jerk_limited(q0, q1, limits, DT)
        np.testing.assert_allclose(pos[-1], q1)
        assert not np.any(vel[-1]) and not np.any(acc[-1])
        assert np.all(np.abs(vel) <= limits.velocity * (1 + 1e-9))
        assert np.all(np.abs(acc) <= limits.acceleration * (1 + 1e-9))
        # finite differences agree: the samples are one trajectory
        fd = np.diff(np.vstack([q0, pos]), axis=0) / DT
        assert np.all(np.abs(fd) <= limits.velocity * 1.001)
        # every joint in phase: the path is the segment q0 -> q1 that the collision checker cleared
        s = (pos - q0) / (q1 - q0)
        assert np.ptp(s, axis=1).max() < 1e-6
        # the leading joint reaches its speed or acceleration limit somewhere: nothing is left unused
        used = max(np.max(np.abs(vel) / limits.velocity), np.max(np.abs(acc) / limits.acceleration))
        assert used > 0.97


def test_limits_scale_as_the_same_motion_played_faster_and_reject_bad_fractions():
    lim = JointLimits(np.array([2.0]), np.array([4.0]), np.array([8.0]))
    half = lim.scaled(0.5)
    assert (half.velocity[0], half.acceleration[0], half.jerk[0]) == (1.0, 1.0, 1.0)
    assert lim.capped(1.5).velocity[0] == 1.5
    for bad in (0.0, 1.5):
        with pytest.raises(ConfigError, match="speed fraction"):
            lim.scaled(bad)
    with pytest.raises(ConfigError, match="motion profile"):
        CellConfig(control=ControlConfig(motion="fast"))
    with pytest.raises(ConfigError, match="speed_fraction"):
        CellConfig(control=ControlConfig(speed_fraction=0.0))


def test_a_robot_needs_a_limit_per_joint():
    with pytest.raises(ConfigError, match="accel_limits"):
        replace(ROBOTS["ur5e"], accel_limits=(8.0,) * 5)


def test_configs_from_before_the_profiles_run_with_the_quintic_one():
    old = CellConfig().to_dict()
    for key in ("motion", "speed_fraction", "free_speed_mps"):
        del old["control"][key]
    control = CellConfig.from_dict(old).control
    assert (control.motion, control.free_speed_mps) == ("quintic", 0.25)
    assert CellConfig.from_dict(CellConfig().to_dict()) == CellConfig()


def _cell(plastic, robot="ur5e", motion="time_optimal"):
    product, plan = plastic
    cfg = CellConfig(robot=robot, control=ControlConfig(motion=motion))
    return Cell(build_world(product, plan, cfg), cfg)


def _targets():
    rng = np.random.default_rng(11)
    for _ in range(8):
        p = (rng.uniform(0.38, 0.62), rng.uniform(-0.2, 0.14), rng.uniform(0.05, 0.3))
        yield Pose.from_arrays(p, tool_down(rng.uniform(-1.2, 1.2)))


class _PeakTorque:
    """An observer that keeps each arm joint's largest actuator torque [N·m]."""

    def __init__(self, cell):
        self.peak = np.zeros(cell._robot.dof)

    def on_step(self, cell):
        np.maximum(self.peak, np.abs(cell._d.actuator_force[cell._act]), out=self.peak)

    def annotate(self, *_args):
        pass


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_time_optimal_transfers_stay_within_the_torque_limits_and_arrive(plastic, robot):
    """Random transfers over the work area: the joint torques never reach the actuators' saturation (the
    limits are ones the arm can follow), every move arrives within the pass tolerance, a picture waits until
    the arm is still, and the same moves take longer under the quintic profile."""
    durations = {}
    for motion in ("time_optimal", "quintic"):
        cell = _cell(plastic, robot, motion)
        limit = np.array(ROBOTS[robot].torque_limits)
        peak = _PeakTorque(cell)
        cell.observer = peak
        total = 0.0
        for target in _targets():
            res = cell.move_to(target)
            assert res.reached
            total += res.duration_s
            q, _ = cell.joint_state()
            assert np.max(np.abs(q - cell.ik(target, q))) < PASS_TOL_RAD * 1.01
            cell.capture_depth()
            assert np.max(np.abs(cell.joint_state()[1])) < STILL_SPEED_RADPS
        assert np.all(peak.peak < 0.95 * limit), (peak.peak / limit).round(2)
        durations[motion] = total
    assert durations["time_optimal"] < 0.8 * durations["quintic"]


@pytest.mark.parametrize("motion", ["time_optimal", "quintic"])
def test_a_push_that_stalls_ends_early_only_under_the_time_optimal_profile(plastic, motion):
    cell = _cell(plastic, motion=motion)
    cell.move_to(Pose.from_arrays((0.45, 0.0, 0.03), tool_down()))
    cell.grip()
    cell.zero_wrench()
    res = cell.move_compliant(
        Pose.from_arrays((0.45, 0.0, 0.0), tool_down()), force=(0.0, 0.0, -10.0), timeout_s=2.0, stall_s=0.2
    )  # the table stops it: the reference arrives after 1 s (3 cm at 3 cm/s)
    assert not res.reached
    if motion == "time_optimal":
        assert res.stalled and res.duration_s < 1.6
    else:
        assert not res.stalled and res.duration_s > 2.9


def test_a_push_past_its_goal_depth_has_reached_it(plastic):
    """A push whose force carries the TCP beyond the goal (a part seated, the jaws sliding on along it)
    has arrived; the 3-D tolerance alone would run it to its timeout."""
    cell = _cell(plastic)
    cell.move_to(Pose.from_arrays((0.45, 0.0, 0.12), tool_down()))
    goal = Pose.from_arrays((0.45, 0.0, 0.10), tool_down())
    res = cell.move_compliant(goal, force=(0.0, 0.0, -15.0), timeout_s=2.0, stall_s=0.2)
    assert res.reached and res.duration_s < 1.5
    assert cell.tool_pose().p[2] < 0.10 + 3e-4


def test_bench_cycle_time_compares_the_profiles_on_the_same_trials(tmp_path):
    from conftest import run_cli

    out = tmp_path / "ct"
    r = run_cli(
        "bench", "cycle-time", "--trials", "1", "--seed", "7", "--skills", "baseline", "--out", str(out)
    )
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    runs = s["runs"]
    assert set(runs) == {"baseline/quintic", "baseline/time_optimal"}
    assert all(v["completed"] == 1 for v in runs.values())
    assert s["ratios"]["baseline"]["cycle_time_optimal_over_quintic"] < 0.8
    fast = runs["baseline/time_optimal"]
    # the phases cover the trial but its first 0.2 s (the cell settling before the first step)
    assert sum(fast["phase_mean_s"].values()) == pytest.approx(fast["mean_cycle_s"] - 0.2, abs=0.05)
    assert (out / "cycle_phases.png").stat().st_size > 0
    assert (out / "results.md").read_text().count("|") > 10
    bad = run_cli("bench", "cycle-time", "--motions", "warp", "--out", str(tmp_path / "bad"))
    assert bad.returncode != 0 and "unknown motion profile" in bad.stderr
