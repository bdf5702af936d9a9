"""Insertion strategies on the precision cell (seed 001 §4–5), the tilt touch, jam detection on a
simulated jam, the force limit, and the grasp choice."""

import math

import numpy as np
import pytest

from jigless.cad.shaft_hole import shaft_hole
from jigless.envs.insertion import stage_insertion
from jigless.errors import ConfigError
from jigless.pose import Pose
from jigless.runs.insertion import InsertionTrialConfig, run_insertion_trial
from jigless.samples import sample_path
from jigless.samples.peghole import PEGHOLE_VARIANTS
from jigless.sim.config import precision_cell
from jigless.sim.controllers import Admittance
from jigless.sim.randomize import draw_insertion_conditions
from jigless.skills.grasp_choice import (
    GraspQ,
    disturbance_torque,
    grasp_candidates,
    gravity_torque,
    naive_grasp,
    reward,
    torque_minimising_grasp,
)
from jigless.skills.insertion import STRATEGIES, InsertionParams, jam_in_trace, tilt_from_touch
from jigless.skills.jamming import jam_angle


@pytest.fixture(scope="module")
def c021():
    return str(sample_path("peghole-c021"))


def test_tilt_from_touch_inverts_the_rim_contact_geometry():
    r = 0.0125
    for phi, g in ((math.radians(4.0), 0.052), (math.radians(-7.5), 0.045), (math.radians(0.8), 0.06)):
        # the lowest rim point, tool frame (z down): bottom centre g·(0, sin φ, cos φ), rim point r across
        s = math.copysign(1.0, phi)
        corner = g * np.array([0.0, math.sin(phi), math.cos(phi)]) - s * r * np.array(
            [0.0, math.cos(phi), -math.sin(phi)]
        )
        f = np.array([0.0, 0.0, -5.0])
        w = np.concatenate([f, np.cross(corner, f)])
        phi_est, g_est = tilt_from_touch(w, float(corner[2]), r)
        assert phi_est == pytest.approx(phi, abs=1e-9)
        assert g_est == pytest.approx(g, abs=1e-9)


@pytest.mark.parametrize("strategy", list(STRATEGIES))
def test_each_strategy_inserts_in_an_easy_case(c021, strategy):
    cfg = InsertionTrialConfig(c021, strategy=strategy, max_deviation_m=0.003, max_angle_deg=2.0)
    r = run_insertion_trial(cfg, seed=11)
    assert r.success and r.claimed and not r.aborted, r
    assert r.max_force_n < 50.0
    assert r.error_z_m < 1e-3
    # the camera found the displaced block, the touch found the tilt in the jaws
    assert r.info["localisation_error_m"] < 3e-4
    assert r.info["tilt_est_deg"] == pytest.approx(r.tilt_deg, abs=0.6)


def test_the_jamming_strategy_copes_with_the_table_2_extremes(c021):
    """15 mm off, 8° in the jaws: still inserted, under the 50 N limit."""
    cfg = InsertionTrialConfig(c021, strategy="jamming")
    seed = next(
        s
        for s in range(200)
        if (c := draw_insertion_conditions(np.random.default_rng(s)))
        and math.hypot(*c[0]) > 0.011
        and c[1] > math.radians(5.5)
    )
    r = run_insertion_trial(cfg, seed=seed)
    assert r.deviation_m > 0.011 and r.angle_deg > 5.5
    assert r.success, r


def test_jam_detection_fires_on_a_simulated_jam_and_not_on_free_motion(c021):
    """A shaft tilted 3° in the jaws, pushed uncorrected into the chamfered hole: a descent in free air does
    not fire the detector; the push does, once the shaft touches the bore below its entry chamfer (the
    lateral moment steps: condition 2 fires on that first wall contact in a push, as the paper's Step 4
    expects it at the second one in a translation); and the shaft ends in a two-point jam whose depth below
    the bore's edge gives its true tilt by the two-point relation.

    (This test once read the depth of the shaft's axis end from the surface, 0.65 mm short of its lowest
    rim point and 1 mm above the edge that jams it, and asserted the angle of the detector's first firing:
    4.26° for a 3° tilt on this code and machine, a figure that rests on where a moment step falls.)"""
    sh = shaft_hole(c021)
    cfg = precision_cell()
    tilt = math.radians(3.0)
    g = torque_minimising_grasp(sh).grasp_from_bottom_m
    world, cell, task = stage_insertion(sh, cfg, g, tilt, (0.0, 0.0), 0.0)
    p = InsertionParams()
    # bring the bottom centre over the hole (the tilt swings it sideways by g·sin α)
    tp = cell.tool_pose()
    shift = tp.rotation @ np.array([0.0, -g * math.sin(tilt), 0.0])
    cell.move_linear(Pose.from_arrays(tp.p + shift, tp.q), 0.1)
    cell.zero_wrench()
    free: list[np.ndarray] = []
    tp = cell.tool_pose()
    cell.move_compliant(
        Pose.from_arrays(tp.p - [0, 0, 0.006], tp.q), speed_mps=0.01, timeout_s=0.1, trace=free
    )
    protrusion = g * math.cos(tilt) + 0.5 * task.shaft_d * math.sin(tilt)  # the lowest rim point
    assert jam_in_trace(np.array(free), task.surface_z, protrusion, p, cell.control_dt) is None
    body = world.part_body[sh.shaft]
    truth: list[tuple[float, float]] = []  # per control step: the shaft's tilt [rad] and lowest point [m]

    def record(_w, _x):
        r = world.data.xmat[body].reshape(3, 3)  # oracle-ok: the test's own truth
        a = math.acos(min(1.0, abs(r[2, 2])))
        z = world.data.xpos[body][2] - 0.5 * sh.shaft_length * math.cos(a) - 0.5 * task.shaft_d * math.sin(a)
        truth.append((a, float(z)))
        return False

    trace: list[np.ndarray] = []
    adm = Admittance(mass=0.5, damping=150.0, stiffness=0.0)
    adm.axes[:] = (1.0, 1.0, 0.0)
    tp = cell.tool_pose()
    cell.move_compliant(
        Pose.from_arrays(tp.p - [0, 0, 0.03], tp.q),
        force=(0.0, 0.0, -5.0),
        speed_mps=0.005,
        timeout_s=1.5,
        stiffness=((1500.0, 1500.0, 200.0), 60.0),
        admittance=adm,
        trace=trace,
        guard=record,
    )
    rows = np.array(trace)
    k = jam_in_trace(rows, task.surface_z, protrusion, p, cell.control_dt)
    assert k is not None
    a_k, low_k = truth[k]
    two_point = (task.hole_d - task.shaft_d * math.cos(a_k)) / math.sin(a_k)
    assert task.chamfer_m < task.surface_z - low_k < task.chamfer_m + two_point  # on the bore's wall
    n = round(p.stall_s / cell.control_dt)
    assert rows[-1 - n, 3] - rows[-1, 3] < p.stall_m  # stalled: jammed at the end of the push
    below_edge = task.surface_z - (rows[-1, 3] - protrusion) - task.chamfer_m
    a_end = truth[-1][0]
    assert math.degrees(jam_angle(task.hole_d, task.shaft_d, below_edge)) == pytest.approx(
        math.degrees(a_end), abs=0.5
    )
    cell.close()


def test_the_force_limit_ends_a_trial_as_a_failure(c021):
    # contacts are read at 10 N, twice the limit: the first touch aborts the trial (the limit was 5.2 N over a
    # 5 N push, 0.2 N of margin that a 1e-9 perturbation of the initial state crossed)
    params = InsertionParams(force_limit_n=5.5, touch_force_n=10.0)
    r = run_insertion_trial(InsertionTrialConfig(c021, strategy="straight", params=params), seed=3)
    assert r.aborted and not r.success
    assert r.max_force_n > 5.5


def test_insertion_params_reject_impossible_thresholds():
    with pytest.raises(ConfigError):
        InsertionParams(push_force_n=2.0, contact_force_n=3.0)
    with pytest.raises(ConfigError):
        InsertionParams(force_limit_n=4.0, insert_push_n=5.0)


def test_grasp_candidates_are_feasible_and_the_torque_minimum_is_nearest_the_centre_of_mass(c021):
    sh = shaft_hole(c021)
    cands = grasp_candidates(sh)
    gs = [c.grasp_from_bottom_m for c in cands]
    assert gs == sorted(gs) and len(gs) == 5
    assert gs[0] >= sh.depth  # the pads clear the entry face at full insertion
    assert gs[-1] <= sh.shaft_length
    best = torque_minimising_grasp(sh)
    assert best.lever_m == min(c.lever_m for c in cands)
    assert naive_grasp(sh).grasp_from_bottom_m == gs[-1]
    mass = sh.product.part(sh.shaft).mass
    assert gravity_torque(mass, 0.02, math.pi / 2) == pytest.approx(mass * 9.81 * 0.02)
    assert disturbance_torque(mass, 0.0) == 0.0
    assert disturbance_torque(mass, 0.03) > disturbance_torque(mass, 0.01)


def test_equation_7_reward_and_q_learning_find_the_better_grasp():
    assert reward(False, 1.0, 5.0) == 0.0
    assert reward(True, 6.0, 5.0) == pytest.approx(0.3)
    assert reward(True, 4.0, 5.0) == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    fast = {0: 0.2, 1: 0.9, 2: 0.5}  # chance that each grasp assembles under the threshold
    q = GraspQ.empty(3, lr=0.1, epsilon=0.3)
    for _ in range(600):
        a = q.choose(rng)
        q.update(a, reward(True, 1.0 if rng.uniform() < fast[a] else 9.0, 5.0))
    assert q.choose(rng, greedy=True) == 1
    assert q.q[1] == pytest.approx(0.3 + 0.7 * 0.9, abs=0.1)


def test_bench_insertion_writes_one_row_per_strategy_and_sample(tmp_path):
    from jigless.bench.insertion import ROW_KEYS, insertion_bench

    s = insertion_bench(tmp_path, trials=1, samples=("peghole-c010-sharp",), workers=1)
    rows = s["rows"]
    assert [r["strategy"] for r in rows] == list(STRATEGIES)
    for r in rows:
        assert set(ROW_KEYS) <= set(r)
        assert 0.0 <= r["success_rate"] <= 1.0
        assert r["clearance_m"] == pytest.approx(1e-4) and r["chamfer"] is False
    assert (tmp_path / "insertion.png").stat().st_size > 0
    assert len((tmp_path / "trials.jsonl").read_text().splitlines()) == len(STRATEGIES)


@pytest.mark.slow
def test_bench_seed001_quick_reports_the_papers_figures(tmp_path):
    import json

    from conftest import run_cli

    r = run_cli(
        "bench", "seed001", "--quick", "--seed", 1, "--out", tmp_path, "--no-replays"
    )  # a development seed
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    for k in ("success_rate", "mean_completion_time_s", "mean_max_force_n", "efficiency_gain"):
        assert isinstance(s[k], float), k
    assert 0.0 <= s["success_rate"] <= 1.0 and -1.0 < s["efficiency_gain"] < 1.0
    assert s["mean_max_force_n"] > 0.0
    for f in ("figure8.png", "grasp_learning.png", "grasp_learning.csv", "trials.jsonl"):
        assert (tmp_path / f).exists(), f


def test_the_entry_chamfer_is_read_from_the_cad():
    for name, p in PEGHOLE_VARIANTS.items():
        sh = shaft_hole(str(sample_path(name)))
        assert sh.chamfer == pytest.approx(p.chamfer * 1e-3, abs=1e-6), name
        assert sh.hole_d - sh.shaft_d == pytest.approx(p.clearance * 1e-3, abs=1e-7)


def test_the_insertion_plot_takes_rows_whose_times_are_all_equal(tmp_path):
    """Every trial the same time: numpy's p95 lies a rounding below the mean; the whisker stays ≥ 0."""
    from jigless.bench.insertion import plot_rows

    row = {"sample": "a", "strategy": "s", "success_rate": 1.0, "mean_max_force_n": 3.0}
    plot_rows([{**row, "mean_time_s": 1.0000000000000002, "p95_time_s": 1.0}], tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 0
