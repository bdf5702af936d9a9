import math

import mujoco
import numpy as np
import pytest

from jigless.pose import Pose, axis_angle_quat, quat_angle, quat_mul, tool_down
from jigless.sim.cell import Cell
from jigless.sim.config import CellConfig
from jigless.sim.randomize import refresh
from jigless.sim.robots import ROBOTS
from jigless.sim.staging import stage_assembled
from jigless.sim.world import build_world


def _warnings(d):
    return [i for i in range(len(d.warning)) if d.warning[i].number > 0]


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("name", ["stack4-plastic", "stack4-metal"])
def test_scene_compiles_and_steps_under_random_control_without_warnings(sample_dir, name, robot):
    from jigless.cad import analyze, read_step

    product = read_step(sample_dir / f"{name}.step")
    world = build_world(product, analyze(product), CellConfig(robot=robot))
    m, d = world.model, world.data
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0].copy(), m.actuator_ctrlrange[:, 1].copy()
    q0 = d.qpos[world.arm_qadr].copy()
    steps = int(1.0 / m.opt.timestep)
    for k in range(steps):
        if k % 50 == 0:
            d.ctrl[world.arm_act] = q0 + rng.uniform(-0.3, 0.3, len(q0))
            d.ctrl[world.grip_act] = rng.uniform(lo[world.grip_act], hi[world.grip_act])
        mujoco.mj_step(m, d)
    assert _warnings(d) == []
    assert np.all(np.isfinite(d.qpos))


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_ik_and_control_reach_random_poses(plastic, robot):
    product, plan = plastic
    cfg = CellConfig(robot=robot)
    cell = Cell(build_world(product, plan, cfg), cfg)
    rng = np.random.default_rng(1)
    for _ in range(20):
        # the cell's work volume: over the feeder row (x 0.36-0.66 m at y = -0.22 m) and the assembly area
        # (0.50, 0.10) ± 0.05 m, from grasp height to the camera's looks
        p = (rng.uniform(0.36, 0.64), rng.uniform(-0.22, 0.15), rng.uniform(0.03, 0.30))
        yaw = rng.uniform(-math.pi / 2, math.pi / 2)
        target = Pose.from_arrays(p, tool_down(yaw))
        res = cell.move_to(target)
        assert res.reached
        cell.settle()  # the time-optimal profile leaves the fine settle to what needs it
        got = cell.tool_pose()
        assert np.linalg.norm(got.p - target.p) < 1e-3
        assert math.degrees(quat_angle(got.q, target.q)) < 0.5


def _robot_push_shaft(product, plan, force):
    """The robot holds the shaft over the bottom's bore (placed exactly, as a physics test may) and pushes it
    down under Cartesian impedance with ``force`` [N] on top; returns (world, shaft height error [m])."""
    from jigless.planning.tasks import Action, primitives
    from jigless.skills.cad_guided import CadGrasp, step_geometry
    from jigless.skills.knowledge import Memory, knowledge_for

    cfg = CellConfig()
    w = build_world(product, plan, cfg)
    cell = Cell(w, cfg)
    base = product.part(plan.base)
    adr = w.part_qadr[plan.base]
    w.data.qpos[adr : adr + 3] = (*cfg.assembly_area, base.bbox_center[2] - base.bbox_min[2] + 1e-4)
    refresh(w)
    cell.wait(0.2)
    kn = knowledge_for(product, plan, cfg)
    step = plan.steps[1]
    assert CadGrasp().run(cell, step, kn, Memory()).success_claimed
    prims = {p.action: p for p in primitives(step, *step_geometry(step, kn))}
    b = w.data.xpos[w.part_body[plan.base]].copy()
    cell.move_to(Pose.from_arrays((b[0], b[1], prims[Action.PLACE].tcp_height), tool_down()))
    cell.move_compliant(
        Pose.from_arrays((b[0], b[1], prims[Action.INSERT].tcp_height), tool_down()),
        force=(0.0, 0.0, -force),
        timeout_s=1.5,
    )
    rel = w.data.xpos[w.part_body[step.part]] - w.data.xpos[w.part_body[plan.base]]
    return w, float(rel[2] - step.offset_from_base[2])


def test_snap_fit_needs_real_force(plastic):
    product, plan = plastic
    required = plan.steps[1].joint.required_force
    _, err_weak = _robot_push_shaft(product, plan, 0.25 * required)
    assert err_weak > 0.003, "a quarter of the required force seated the snap fit"
    w, err_strong = _robot_push_shaft(product, plan, 1.6 * required)
    assert abs(err_strong) < 0.0005, "1.6 × the required force did not seat the snap fit"
    assert _warnings(w.data) == []


def test_peg_in_hole_needs_no_force(plastic):
    """The spring dropped over a seated shaft slides down to its seat under its own weight."""
    product, plan = plastic
    cfg = CellConfig()
    w = build_world(product, plan, cfg)
    stage_assembled(w, product, plan, cfg.assembly_area, steps=3)  # bottom, shaft and the spring in place
    spring = plan.steps[2]
    w.data.qpos[w.part_qadr[spring.part] + 2] += 0.02  # ... then lifted 2 cm: it must slide home alone
    refresh(w)
    for _ in range(int(1.0 / w.model.opt.timestep)):
        mujoco.mj_step(w.model, w.data)
    rel = w.data.xpos[w.part_body[spring.part]] - w.data.xpos[w.part_body[plan.base]]
    assert abs(rel[2] - spring.offset_from_base[2]) < 0.0005
    assert _warnings(w.data) == []


def test_gravity_compensation_cancels_the_tool_weight_in_any_orientation(plastic):
    product, plan = plastic
    cfg = CellConfig()
    cell = Cell(build_world(product, plan, cfg), cfg)
    for tilt in (0.0, 0.4, 0.8):
        q = tool_down(0.3)
        tilted = quat_mul(axis_angle_quat((1.0, 0.0, 0.0), tilt), q)
        cell.move_to(Pose.from_arrays((0.45, 0.0, 0.3), tilted))
        cell.wait(0.3)
        w = cell.wrench()
        assert np.linalg.norm(w.force) < 0.05 and np.linalg.norm(w.torque) < 0.01, (tilt, w)


def test_a_known_push_reads_its_force_in_the_tool_frame(plastic):
    product, plan = plastic
    cfg = CellConfig()
    world = build_world(product, plan, cfg)
    cell = Cell(world, cfg)
    cell.move_to(Pose.from_arrays((0.45, 0.0, 0.3), tool_down(0.5)))
    cell.wait(0.2)
    cell.zero_wrench()
    m, d = world.model, world.data
    push = np.array([3.0, -2.0, 5.0])  # world frame [N], at the TCP
    body = m.site_bodyid[world.tcp_site]
    for _ in range(300):  # the push acts at the TCP: a force at the body's COM plus its moment
        arm = d.site_xpos[world.tcp_site] - d.xipos[body]
        d.xfrc_applied[body] = np.concatenate([push, np.cross(arm, push)])
        mujoco.mj_step(m, d)
    rot = d.site_xmat[world.tcp_site].reshape(3, 3)
    w = cell.wrench("tool")
    assert np.allclose(w.force, rot.T @ push, atol=0.05)
    assert np.linalg.norm(w.torque) < 0.01  # a push at the TCP has no moment about it
    ws = cell.wrench("sensor")
    assert np.linalg.norm(ws.torque) > 0.3  # but about the flange, 0.15 m away, it has


def test_a_held_weight_reads_m_g_along_gravity(sample_dir):
    from jigless.cad import analyze, read_step
    from jigless.skills.cad_guided import CadGrasp
    from jigless.skills.knowledge import Memory, knowledge_for

    product = read_step(sample_dir / "stack4-metal.step")
    plan = analyze(product)
    cfg = CellConfig()
    world = build_world(product, plan, cfg)
    cell = Cell(world, cfg)
    cell.wait(0.2)
    kn = knowledge_for(product, plan, cfg)
    part = product.part(plan.base)
    assert CadGrasp().run(cell, plan.steps[0], kn, Memory()).success_claimed
    cell.wait(0.5)
    cell.set_payload(0.0)  # the grasp skill declared the part's weight; undo that to see it
    rot = world.data.site_xmat[world.tcp_site].reshape(3, 3)
    f_world = rot @ np.array(cell.wrench().force)
    assert np.allclose(f_world, [0.0, 0.0, -part.mass * 9.81], atol=0.03 * part.mass * 9.81)
    cell.set_payload(part.mass, (0.0, 0.0, 0.0))  # the part's weight is now expected: nothing left over
    assert abs(cell.wrench().force[2]) < 0.03 * part.mass * 9.81


def _push_tcp(world, force):
    """Hold an external force [N] (world frame) on the TCP until changed (MuJoCo keeps xfrc_applied)."""
    d = world.data
    body = world.model.site_bodyid[world.tcp_site]
    arm = d.site_xpos[world.tcp_site] - d.xipos[body]
    d.xfrc_applied[body] = np.concatenate([force, np.cross(arm, force)])


def test_admittance_gives_way_to_an_applied_force(plastic):
    from jigless.sim.controllers import Admittance

    product, plan = plastic
    cfg = CellConfig()
    moved = {}
    for name, adm in (("impedance", None), ("admittance", Admittance(stiffness=500.0))):
        world = build_world(product, plan, cfg)
        cell = Cell(world, cfg)
        hold = Pose.from_arrays((0.45, 0.0, 0.3), tool_down())
        cell.move_to(hold)
        cell.wait(0.2)
        cell.zero_wrench()
        _push_tcp(world, np.array([4.0, 0.0, 0.0]))
        cell.move_compliant(hold, timeout_s=1.5, admittance=adm, stop_tol_m=0.0)
        moved[name] = cell.tool_pose().p - hold.p
    assert moved["admittance"][0] > 0.004  # ≈ 4 N / 500 N/m = 8 mm, plus the impedance's own yield
    assert moved["admittance"][0] > 2 * moved["impedance"][0] > 0
    assert abs(moved["admittance"][1]) < 0.001


def test_the_force_limit_aborts_a_push_into_the_table(plastic):
    product, plan = plastic
    cfg = CellConfig()
    cell = Cell(build_world(product, plan, cfg), cfg)
    cell.move_to(Pose.from_arrays((0.45, 0.0, 0.05), tool_down()))
    cell.grip()
    cell.zero_wrench()
    res = cell.move_compliant(
        Pose.from_arrays((0.45, 0.0, -0.05), tool_down()),
        speed_mps=0.05,
        timeout_s=2.0,
        force_limit_n=50.0,
        stiffness=(3000.0, 60.0),
    )
    assert res.aborted and not res.reached
    assert 50.0 < res.max_force_n < 65.0


def test_ray_cast_depth_matches_the_rendered_one(plastic):
    from jigless.skills.localize import camera_over

    product, plan = plastic
    cfg = CellConfig()
    cell = Cell(build_world(product, plan, cfg), cfg)
    cell.move_to(camera_over(cell, cfg.feeder_origin, 0.15))
    try:
        rendered = cell.capture_depth().depth
    except Exception as e:  # pragma: no cover - machines without OpenGL
        pytest.skip(f"no OpenGL: {e}")
    if cell._depth.raycast:
        pytest.skip("no OpenGL context: the Cell already ray-casts")
    cell._depth.raycast = True
    cast = cell.capture_depth().depth
    assert np.max(np.abs(rendered - cast)) < 1e-4
    assert (rendered < 0.2).mean() > 0.05  # the part is in view
