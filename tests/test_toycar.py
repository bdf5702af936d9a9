"""Seed 003's cell parts: the toy car (a wheel on an axle stub, 0.11 mm radial clearance) and the
PGC-140-50-like gripper on the iiwa — a wheel gripped off-centre ends centred along the stroke and keeps
its offset along the fingers (Figure 7), and the collision model keeps the fit's clearance."""

import dataclasses
import json
import math

import mujoco
import numpy as np
import pytest

from jigless.cad import JointType, analyze, read_step
from jigless.cad.profile import turned_model
from jigless.errors import ConfigError, UnknownNameError
from jigless.pose import Pose, tool_down
from jigless.samples import SAMPLES, export_sample
from jigless.samples.toycar import TOYCAR, ToycarParams
from jigless.sim.cell import Cell
from jigless.sim.config import CellConfig, GripperConfig
from jigless.sim.evaluation import penetrating
from jigless.sim.grippers import GRIPPERS, gripper_model
from jigless.sim.randomize import refresh
from jigless.sim.staging import clamp_part, stage_assembled
from jigless.sim.world import build_world

MM = 1e-3
PICK_XY = (0.45, -0.20)
"""Where the wheel lies in the pick area [m] (within the iiwa's reach, tool down)."""
BOX = mujoco.mjtGeom.mjGEOM_BOX
TIP_CLEARANCE_M = 0.001
"""The fingertips stop this far above the table [m]."""


@pytest.fixture(scope="module")
def toycar(tmp_path_factory):
    path = export_sample("toycar", tmp_path_factory.mktemp("toycar") / "toycar.step")
    product = read_step(path)
    return path, product, analyze(product)


def _pgc_cell(force_n=None):
    return CellConfig(robot="kuka-iiwa14", gripper=GripperConfig.of("pgc-140-50", force_n))


def test_the_toycar_analyses_to_the_wheel_going_over_the_stub_with_the_papers_clearance(toycar):
    path, product, plan = toycar
    assert "toycar" in SAMPLES
    assert [s.part for s in plan.steps] == ["body", "wheel"] and plan.base == "body"
    j = plan.steps[1].joint
    assert j.type == JointType.PEG_IN_HOLE and j.receiving == "body"
    assert j.clearance == pytest.approx(0.11 * MM, abs=1e-7)  # radial: the bore is Ø6.22 on a Ø6 stub
    assert j.moving_feature_inward  # the moving wheel carries the hole
    assert j.hole_radius == pytest.approx(3.11 * MM, abs=1e-7)
    assert j.shaft_radius == pytest.approx(3.0 * MM, abs=1e-7)
    assert j.depth == pytest.approx(TOYCAR.stub_length * MM, abs=1e-6)
    assert j.axis == pytest.approx((0.0, 0.0, -1.0))
    wheel, body = product.part("wheel"), product.part("body")
    assert wheel.size == pytest.approx((30 * MM, 30 * MM, 12 * MM), abs=1e-6)
    assert body.size == pytest.approx((70 * MM, 70 * MM, 37 * MM), abs=1e-6)
    for part in (wheel, body):
        assert part.material.name == "ABS" and part.material.density == pytest.approx(1050.0)
    assert wheel.mass == pytest.approx(1050.0 * math.pi * 12e-3 * (15e-3**2 - 3.11e-3**2), rel=1e-3)

    from conftest import run_cli

    r = run_cli("analyze", path, "--json")
    assert r.returncode == 0, r.stderr
    step = json.loads(r.stdout)["plan"]["steps"][1]
    assert (step["part"], step["joint"], step["mates_with"]) == ("wheel", "peg_in_hole", "body")
    assert step["clearance"] == pytest.approx(0.11 * MM, abs=1e-7)


def test_inconsistent_toycar_dimensions_are_a_typed_error():
    with pytest.raises(ConfigError, match="clearance must be positive"):
        ToycarParams(clearance=0.0)
    with pytest.raises(ConfigError, match="stub must be shorter"):
        ToycarParams(stub_length=15.0)
    with pytest.raises(ConfigError, match="rim of at least 1 mm"):
        ToycarParams(chamfer=11.0)


def test_both_parts_are_turned_and_their_collision_geometry_keeps_the_cad_radii(toycar):
    """The wheel is one bored band (a ring of boxes whose inner faces lie on the Ø6.22 bore), the body a
    block, a shoulder and the Ø6 stub (a cylinder primitive of the CAD radius)."""
    _path, product, plan = toycar
    tw, tb = turned_model(product.part("wheel")), turned_model(product.part("body"))
    assert tw is not None and tb is not None
    assert [(b.r_in, b.r_out0) for b in tw.bands] == [pytest.approx((3.11 * MM, 15 * MM))]
    assert [b.r_out0 for b in tb.bands] == pytest.approx([35 * MM, 5 * MM, 3 * MM])
    assert all(b.r_in == 0 for b in tb.bands)
    world = build_world(product, plan, _pgc_cell())
    m = world.model
    rings = [
        g for g in range(m.ngeom) if m.geom_bodyid[g] == world.part_body["wheel"] and m.geom_type[g] == BOX
    ]
    inner = [float(np.hypot(*m.geom_pos[g][:2]) - m.geom_size[g][0]) for g in rings]
    assert len(inner) == 16 and inner == pytest.approx([3.11 * MM] * 16, abs=1e-9)
    body = world.part_body["body"]
    cyls = {round(float(m.geom_size[g][0]), 6) for g in range(m.ngeom) if m.geom_bodyid[g] == body}
    assert 0.003 in cyls  # the stub, at its CAD radius


def test_the_free_clearance_of_the_wheel_on_the_stub_is_the_cad_one(toycar):
    """The wheel 5 mm down the stub, slid along eight directions until its collision geometry first
    touches the stub: 0.11 mm each way (the bore is a 16-gon of inscribed radius 3.11 mm, each of these
    directions a face normal)."""
    _path, product, plan = toycar
    world = build_world(product, plan, _pgc_cell())
    stage_assembled(world, product, plan, (0.5, 0.1))
    adr = world.part_qadr["wheel"]
    d = world.data
    d.qpos[adr + 2] += 0.005
    centre = d.qpos[adr : adr + 2].copy()
    assert not penetrating(world, "wheel", "body")
    for k in range(8):
        u = np.array([math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)])
        lo, hi = 0.0, 0.3 * MM
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            d.qpos[adr : adr + 2] = centre + mid * u
            lo, hi = (lo, mid) if penetrating(world, "wheel", "body") else (mid, hi)
        assert lo == pytest.approx(0.11 * MM, abs=2e-6), (k, lo)


def _drop_wheel(world, product, plan, off_xy):
    """The body clamped at the station, the free wheel 0.5 mm over the stub's end moved ``off_xy`` [m];
    after 0.8 s, the wheel's height above its seat [m]."""
    stage_assembled(world, product, plan, (0.5, 0.1))
    clamp_part(world, "body")
    adr = world.part_qadr["wheel"]
    d = world.data
    seat = d.qpos[adr : adr + 3].copy()
    d.qpos[adr : adr + 3] = seat + np.array([off_xy[0], off_xy[1], (TOYCAR.stub_length + 0.5) * MM])
    refresh(world)
    mujoco.mj_step(world.model, d, round(0.8 / world.model.opt.timestep))
    assert not any(w.number for w in d.warning)
    return float(d.qpos[adr + 2] - seat[2])


def test_a_dropped_wheel_seats_within_the_clearance_and_stays_on_the_stub_end_0_3_mm_off(toycar):
    _path, product, plan = toycar
    world = build_world(product, plan, _pgc_cell())
    for off in ((0.0, 0.0), (0.08 * MM, 0.0), (-0.05 * MM, 0.05 * MM)):
        assert _drop_wheel(world, product, plan, off) == pytest.approx(0.0, abs=0.02 * MM), off
    for off in ((0.3 * MM, 0.0), (0.0, -0.3 * MM)):
        # no search: the bore's rim lands on the stub's end (the free wheel then tips off it)
        assert _drop_wheel(world, product, plan, off) > 0.5 * TOYCAR.stub_length * MM, off


def test_the_pgc_gripper_is_a_registry_entry_with_its_data_sheet_numbers():
    pgc = gripper_model("pgc-140-50")
    assert set(GRIPPERS) == {"robotiq-2f85", "pgc-140-50"}
    assert (pgc.stroke_m, pgc.force_range_n, pgc.mass_kg) == (0.050, (40.0, 140.0), 1.0)
    assert pgc.jaw_speed_mps * 0.6 == pytest.approx(0.025)  # 50 mm in 0.6 s, both jaws
    assert GripperConfig.of("pgc-140-50").jaw_speed_mps == pytest.approx(0.003)  # closing onto a part
    with pytest.raises(ConfigError, match=r"jaw_speed_mps must lie in \(0, 0.04167\] m/s for the PGC-140-50"):
        dataclasses.replace(GripperConfig.of("pgc-140-50"), jaw_speed_mps=0.05)
    assert GripperConfig() == GripperConfig.of("robotiq-2f85")  # the default cell is unchanged
    cfg = GripperConfig.of("pgc-140-50", 60.0)
    assert (cfg.kind, cfg.stroke_m, cfg.grip_force_n) == ("pgc-140-50", 0.050, 60.0)
    with pytest.raises(ConfigError, match=r"grip_force_n must lie in the PGC-140-50's 40–140 N, got 200"):
        GripperConfig.of("pgc-140-50", 200.0)
    with pytest.raises(ConfigError, match=r"grip_force_n must lie in the 2F-85's 20–235 N, got 300"):
        CellConfig(gripper=GripperConfig(grip_force_n=300.0))
    with pytest.raises(ConfigError, match=r"stroke_m must be the PGC-140-50's 0.05 m"):
        GripperConfig(kind="pgc-140-50")
    with pytest.raises(UnknownNameError, match=r"unknown gripper 'nope'; valid: pgc-140-50, robotiq-2f85"):
        GripperConfig.of("nope")
    assert CellConfig.from_dict(_pgc_cell().to_dict()) == _pgc_cell()


class _Pick:
    """The iiwa with the PGC over the pick area, tool down, its fingertips 1 mm above the table."""

    def __init__(self, product, plan, force_n=None):
        self.cfg = _pgc_cell(force_n)
        self.world = build_world(product, plan, self.cfg)
        stage_assembled(self.world, product, plan, (0.5, 0.1), steps=1)  # the body at the station
        self.cell = Cell(self.world, self.cfg)
        self.wheel = product.part("wheel")
        tcp_z = gripper_model("pgc-140-50").pad_half[2] + TIP_CLEARANCE_M
        assert self.cell.move_to(Pose.from_arrays((*PICK_XY, tcp_z), tool_down(0.0))).reached
        self.cell.settle()  # the tests read the tool frame at once
        assert self.cell.gripper_width() == pytest.approx(0.050, abs=1e-5)  # open: 50 mm between the pads

    def _tool(self):
        m, d, w = self.world.model, self.world.data, self.world
        mujoco.mj_kinematics(m, d)
        rot = d.site_xmat[w.tcp_site].reshape(3, 3)
        return rot, d.site_xpos[w.tcp_site].copy()

    def in_tool(self):
        """The wheel's centre in the tool frame (x: the closing axis, y: along the finger faces) [m]."""
        rot, tcp = self._tool()
        return rot.T @ (self.world.data.xpos[self.world.part_body["wheel"]] - tcp)

    def lay(self, dx, dy):
        """Lay the wheel flat on the table, off the TCP by ``dx`` along the stroke and ``dy`` along the
        fingers [m], the jaws open."""
        self.cell.release()
        rot, tcp = self._tool()
        pos = tcp + rot @ np.array([dx, dy, 0.0])
        pos[2] = 0.5 * self.wheel.size[2] + 1e-5
        w, d = self.world, self.world.data
        adr = w.part_qadr["wheel"]
        d.qpos[adr : adr + 3] = pos
        d.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
        dof = w.model.jnt_dofadr[w.model.body_jntadr[w.part_body["wheel"]]]
        d.qvel[dof : dof + 6] = 0.0
        refresh(w)
        self.cell.wait(0.1)


@pytest.mark.parametrize("approach", [None, 0.038])
def test_the_pgc_centres_a_wheel_along_its_stroke_and_keeps_its_offset_along_the_fingers(toycar, approach):
    """Figure 7: closing on the wheel, the jaws push it across the table until it is centred between them
    (the stroke axis is fixed); along the flat finger faces it stays where it lay, held by friction — the
    one degree of freedom of the in-hand error. Also with a fast approach to 38 mm first."""
    _path, product, plan = toycar
    pick = _Pick(product, plan)
    for dx, dy in ((3.0 * MM, 2.0 * MM), (-2.0 * MM, -2.5 * MM), (1.5 * MM, 0.0), (-3.5 * MM, 1.0 * MM)):
        pick.lay(dx, dy)
        before = pick.in_tool()
        assert before[:2] == pytest.approx((dx, dy), abs=0.02 * MM)
        pick.cell.grip(approach_width_m=approach)
        after = pick.in_tool()
        assert abs(after[0]) < 0.05 * MM, (dx, dy, after)
        assert abs(after[1] - before[1]) < 0.1 * MM, (dx, dy, after)
        assert abs(after[2] - before[2]) < 0.2 * MM, (dx, dy, after)  # still on the table
        assert pick.cell.gripper_width() == pytest.approx(30 * MM, abs=1.5 * MM)
    assert not any(w.number for w in pick.world.data.warning)


@pytest.mark.parametrize("force_n", [40.0, 140.0])
def test_the_gripping_force_is_configurable(toycar, force_n):
    """Each pad presses on the gripped wheel with the set force."""
    _path, product, plan = toycar
    pick = _Pick(product, plan, force_n)
    pick.lay(1.0 * MM, 1.0 * MM)
    pick.cell.grip()
    m, d, w = pick.world.model, pick.world.data, pick.world
    wheel = w.part_body["wheel"]
    f6 = np.zeros(6)
    per_pad = dict.fromkeys(w.pad_geoms, 0.0)
    for i in range(d.ncon):
        c = d.contact[i]
        for pad in w.pad_geoms:
            if pad in (c.geom1, c.geom2) and wheel in (m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]):
                mujoco.mj_contactForce(m, d, i, f6)
                per_pad[pad] += f6[0]
    assert list(per_pad.values()) == pytest.approx([force_n, force_n], rel=0.03)
