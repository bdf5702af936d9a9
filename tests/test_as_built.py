"""The robot as built: joint mastering offsets make the physical arm differ slightly from the kinematic
model the robot's controller computes its tool pose with (``jigless.sim.as_built``)."""

import json
import math

import mujoco
import numpy as np
import pytest

from jigless.errors import ConfigError
from jigless.pose import Pose, tool_down
from jigless.sim.as_built import draw_mastering_offsets
from jigless.sim.cell import Cell
from jigless.sim.config import CellConfig
from jigless.sim.controllers import ControllerKinematics
from jigless.sim.eye_in_hand import EyeInHand, KinematicArm, TableScene
from jigless.sim.world import build_world, robot_spec, true_tcp_pose

ROBOTS = ["ur5e", "kuka-iiwa14"]
SIGMA_RAD = math.radians(0.02)
"""A well-mastered arm's joint zeros: 0.02° [rad]."""
TARGET = Pose.from_arrays((0.50, 0.10, 0.15), tool_down(0.3))


def _offsets(robot):
    return draw_mastering_offsets(robot, SIGMA_RAD, np.random.default_rng(3))


def _nominal_fk(robot, q):
    """The nominal robot-only model's TCP position [m] at joint angles ``q`` [rad] (MuJoCo's own FK)."""
    m = robot_spec(CellConfig(robot=robot)).compile()
    d = mujoco.MjData(m)
    d.qpos[: len(q)] = q
    mujoco.mj_kinematics(m, d)
    return d.site_xpos[m.site("tcp").id].copy()


def _site_pose(world):
    d, s = world.data, world.tcp_site
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, d.site_xmat[s])
    return Pose.from_arrays(d.site_xpos[s], q)


def test_an_exact_robot_reports_the_physics_tcp_pose(plastic):
    product, plan = plastic
    cfg = CellConfig()
    world = build_world(product, plan, cfg)
    cell = Cell(world, cfg)
    for _ in range(2):
        assert cell.tool_pose() == _site_pose(world)
        assert true_tcp_pose(world) == cell.tool_pose()
        assert cell.move_to(TARGET).reached
    # the controller's kinematics of an exact robot are views of the physics' site arrays
    kin = ControllerKinematics(world.data, world.tcp_site, slice(0, 6))
    assert kin.exact
    assert np.shares_memory(kin.pos, world.data.site_xpos)
    assert np.shares_memory(kin.rot, world.data.site_xmat)


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_robot_as_built_reaches_its_reported_target_and_misses_the_true_one(plastic, robot):
    product, plan = plastic
    delta = np.array(_offsets(robot))
    cfg = CellConfig(robot=robot, mastering_offsets_rad=tuple(delta))
    world = build_world(product, plan, cfg)
    cell = Cell(world, cfg)
    assert cell.move_to(TARGET).reached
    cell.settle()  # the time-optimal profile leaves the fine settle to what needs it
    assert np.linalg.norm(cell.tool_pose().p - TARGET.p) < 1e-4
    q = world.data.qpos[world.arm_qadr].copy()
    mujoco.mj_kinematics(world.model, world.data)  # the truth at the present encoder angles
    true = true_tcp_pose(world)
    assert 5e-5 < np.linalg.norm(true.p - TARGET.p) < 2e-3
    # the physical joint turns by encoder + δ (not − δ: that one is ~1 mm away)
    assert np.linalg.norm(true.p - _nominal_fk(robot, q + delta)) < 1e-6
    assert np.linalg.norm(cell.tool_pose().p - _nominal_fk(robot, q)) < 1e-9


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_compliant_move_of_the_robot_as_built_stops_on_its_reported_pose(plastic, robot):
    product, plan = plastic
    cfg = CellConfig(robot=robot, mastering_offsets_rad=_offsets(robot))
    world = build_world(product, plan, cfg)
    cell = Cell(world, cfg)
    assert cell.move_to(TARGET).reached
    goal = Pose.from_arrays(TARGET.p + np.array([-0.03, 0.02, 0.04]), TARGET.q)
    tol = 3e-4
    seen = []
    res = cell.move_compliant(goal, stop_tol_m=tol, guard=lambda w, tcp: seen.append(tcp.copy()) is not None)
    assert res.reached and not res.stopped
    reported = cell.tool_pose().p
    assert np.linalg.norm(reported - goal.p) < tol
    # the guard saw the reported pose, and the physical tool is off from it by the mastering error
    assert np.linalg.norm(seen[0] - TARGET.p) < 1e-4
    assert np.linalg.norm(true_tcp_pose(world).p - reported) > 5e-5


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_kinematic_arm_as_built_reports_nominal_kinematics_and_moves_the_tool_by_them(plastic, robot):
    delta = _offsets(robot)
    arm = KinematicArm(robot, delta)
    assert arm.move_to(TARGET).reached
    assert np.linalg.norm(arm.tool_pose().p - TARGET.p) < 2e-5
    true = arm.true_tool_pose()
    assert 5e-5 < np.linalg.norm(true.p - TARGET.p) < 2e-3
    assert np.linalg.norm(true.p - _nominal_fk(robot, arm.q + np.array(delta))) < 1e-9
    # the same robot in the cell, its encoders at the same angles: the same physical tool pose
    product, plan = plastic
    cfg = CellConfig(robot=robot, mastering_offsets_rad=delta)
    world = build_world(product, plan, cfg)
    world.data.qpos[world.arm_qadr] = arm.q
    mujoco.mj_kinematics(world.model, world.data)
    assert np.linalg.norm(true_tcp_pose(world).p - true.p) < 1e-9
    exact = KinematicArm(robot)
    assert exact.true_tool_pose() == exact.tool_pose()


class _RecordingRig:
    """Stands in for an EyeInHandRig: records the tool pose it is asked to render from."""

    def __init__(self):
        self.poses = []

    def render(self, tool_pose, scene, rng):
        self.poses.append(tool_pose)
        return np.zeros((2, 2), dtype=np.uint8)


def test_the_eye_in_hand_camera_moves_with_the_physical_tool():
    arm = KinematicArm("ur5e", _offsets("ur5e"))
    assert arm.move_to(TARGET).reached
    rig = _RecordingRig()
    EyeInHand(arm, rig, TableScene(), np.random.default_rng(0), true_pose=arm.true_tool_pose).capture()
    EyeInHand(arm, rig, TableScene(), np.random.default_rng(0)).capture()
    assert rig.poses == [arm.true_tool_pose(), arm.tool_pose()]
    assert rig.poses[0] != rig.poses[1]


@pytest.mark.parametrize(
    "offsets",
    [
        (0.001,) * 5,  # a UR5e has six joints
        (0.001,) * 7,
        (0.0, 0.0, math.nan, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, math.inf, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.02, 0.0),
        (0.0, -0.01, 0.0, 0.0, 0.0, 0.0),
    ],
)
def test_bad_mastering_offsets_are_a_config_error(offsets):
    with pytest.raises(ConfigError, match="mastering_offsets_rad"):
        CellConfig(mastering_offsets_rad=offsets)
    with pytest.raises(ConfigError, match="mastering_offsets_rad"):
        KinematicArm("ur5e", offsets)


def test_mastering_offsets_are_drawn_per_joint_and_validated():
    for robot, n in (("ur5e", 6), ("kuka-iiwa14", 7)):
        d = draw_mastering_offsets(robot, SIGMA_RAD, np.random.default_rng(0))
        assert len(d) == n and all(isinstance(x, float) and 0 < abs(x) < 5 * SIGMA_RAD for x in d)
    assert draw_mastering_offsets("ur5e", SIGMA_RAD, np.random.default_rng(0)) == draw_mastering_offsets(
        "ur5e", SIGMA_RAD, np.random.default_rng(0)
    )
    with pytest.raises(ConfigError):
        draw_mastering_offsets("ur5e", -1e-4, np.random.default_rng(0))


def test_the_cell_config_round_trips_its_mastering_offsets():
    cfg = CellConfig(robot="kuka-iiwa14", mastering_offsets_rad=_offsets("kuka-iiwa14"))
    back = CellConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert back == cfg
    assert isinstance(back.mastering_offsets_rad, tuple)
    old = cfg.to_dict()
    del old["mastering_offsets_rad"]  # a configuration written before the robot as built
    assert CellConfig.from_dict(old).mastering_offsets_rad == ()


def test_a_depth_image_is_reported_from_where_the_robot_believes_its_camera_is(plastic):
    """The picture comes from the physical camera; the pose it carries is the robot's own (nominal tool pose ×
    the mount), so a skill back-projecting it makes the robot's error, as a real one would."""
    product, plan = plastic
    cfg = CellConfig(robot="kuka-iiwa14", mastering_offsets_rad=_offsets("kuka-iiwa14"))
    world = build_world(product, plan, cfg)
    cell = Cell(world, cfg)
    assert cell.move_to(TARGET).reached
    img = cell.capture_depth()
    d, cid = world.data, world.cam_id
    physical = Pose.from_arrays(d.cam_xpos[cid], _site_quat(d.cam_xmat[cid]))
    mount = true_tcp_pose(world).inverse() @ physical
    expected = cell.tool_pose() @ mount
    assert np.linalg.norm(img.camera_pose.p - expected.p) < 1e-9
    assert np.linalg.norm(img.camera_pose.p - physical.p) > 5e-5


def _site_quat(mat):
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, mat)
    return q
