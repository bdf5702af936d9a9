import math

import mujoco
import numpy as np
import pytest

from jigless.pose import Pose, quat_angle
from jigless.sim.cell import Cell, tool_down
from jigless.sim.config import CellConfig
from jigless.sim.randomize import wake
from jigless.sim.world import build_world


def _warnings(d):
    return [i for i in range(len(d.warning)) if d.warning[i].number > 0]


@pytest.mark.parametrize("name", ["stack4-plastic", "stack4-metal"])
def test_scene_compiles_and_steps_under_random_control_without_warnings(sample_dir, name):
    from jigless.cad import analyze, read_step

    product = read_step(sample_dir / f"{name}.step")
    world = build_world(product, analyze(product), CellConfig())
    m, d = world.model, world.data
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0].copy(), m.actuator_ctrlrange[:, 1].copy()
    q0 = d.qpos[world.arm_qadr].copy()
    steps = int(1.0 / m.opt.timestep)
    for k in range(steps):
        if k % 50 == 0:
            d.ctrl[world.arm_act] = q0 + rng.uniform(-0.3, 0.3, 6)
            d.ctrl[world.grip_act] = rng.uniform(lo[world.grip_act], hi[world.grip_act])
        mujoco.mj_step(m, d)
    assert _warnings(d) == []
    assert np.all(np.isfinite(d.qpos))


def test_ik_and_control_reach_random_poses(plastic):
    product, plan = plastic
    cfg = CellConfig()
    cell = Cell(build_world(product, plan, cfg), cfg)
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = (rng.uniform(0.3, 0.6), rng.uniform(-0.25, 0.25), rng.uniform(0.08, 0.35))
        yaw = rng.uniform(-math.pi / 2, math.pi / 2)
        target = Pose.from_arrays(p, tool_down(yaw))
        res = cell.move_to(target)
        assert res.reached
        got = cell.tool_pose()
        assert np.linalg.norm(got.p - target.p) < 1e-3
        assert math.degrees(quat_angle(got.q, target.q)) < 0.5


def _stack_world(product, plan):
    cfg = CellConfig()
    w = build_world(product, plan, cfg)
    base = product.part(plan.base)
    z0 = base.bbox_center[2] - base.bbox_min[2]
    spots = {s.part: np.asarray(s.offset_from_base) for s in plan.steps}
    return w, (0.5, 0.1, z0), spots


def _place(w, part, pos):
    adr = w.part_qadr[part]
    w.data.qpos[adr:adr + 3] = pos
    w.data.qpos[adr + 3:adr + 7] = (1, 0, 0, 0)


def _push(w, part, force, seconds=1.0):
    m, d = w.model, w.data
    wake(w, 0)
    b = w.part_body[part]
    d.xfrc_applied[b, 2] = -force
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
    d.xfrc_applied[b, 2] = 0.0


def test_snap_fit_needs_real_force_and_peg_in_hole_does_not(plastic):
    product, plan = plastic
    w, base, spots = _stack_world(product, plan)
    m, d = w.model, w.data
    b = np.asarray(base)
    # park the other parts out of the way
    _place(w, "bottom", b)
    _place(w, "spring", (0.3, -0.3, 0.02))
    _place(w, "top", (0.4, -0.3, 0.02))
    entry = spots["shaft"] + np.array([0, 0, 0.0095])  # the shaft's chamfer just resting in the lip
    _place(w, "shaft", b + entry)
    mujoco.mj_forward(m, d)
    seated_z = b[2] + spots["shaft"][2]
    force = plan.steps[1].joint.required_force
    _push(w, "shaft", 0.25 * force)
    assert d.xpos[w.part_body["shaft"]][2] - seated_z > 0.005, "a quarter of the required force seats the snap fit"
    _push(w, "shaft", 2.0 * force)
    assert abs(d.xpos[w.part_body["shaft"]][2] - seated_z) < 0.0005, "twice the required force fails to seat it"
    # the spring slides over the seated shaft under its own weight (no force)
    _place(w, "spring", b + spots["spring"] + np.array([0, 0, 0.02]))
    _push(w, "spring", 0.0, seconds=1.0)
    assert abs(d.xpos[w.part_body["spring"]][2] - (b[2] + spots["spring"][2])) < 0.0005
    assert _warnings(d) == []


def test_wrench_reads_a_held_load(plastic):
    product, plan = plastic
    cfg = CellConfig()
    cell = Cell(build_world(product, plan, cfg), cfg)
    cell.move_to(Pose.from_arrays((0.45, 0.0, 0.25), tool_down()))
    cell.wait(0.3)
    cell.zero_wrench()
    assert np.allclose(cell.wrench().force, 0, atol=1e-6)
