"""Seed 002's tactile joining (``jigless/BlockJoin-v0``): the task, its controllers, the oracle wall, the data
and the bench. Development structures and seeds only (the bench's are held out)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from jigless.envs.block_join import BlockJoinConfig, BlockJoinEnv, box_sets, engagement_m, join_structures
from jigless.envs.join_controllers import CEMJoinConfig, CEMJoiner, ScriptedJoiner, wall_overlap
from jigless.errors import ConfigError
from jigless.sim.tactile_render import DigitRenderer
from jigless.sim.tracker import TrackerConfig

DEV_SEED = 7


@pytest.fixture(scope="module")
def structures():
    return join_structures(6, DEV_SEED)


def _episode(env, ctl, seed, structure):
    obs, _ = env.reset(seed=seed, options={"structure": structure})
    done, steps = False, 0
    while not done:
        obs, _r, term, trunc, info = env.step(ctl(obs))
        done, steps = term or trunc, steps + 1
    return info["final"], steps


def test_a_start_holds_the_block_above_its_goal_and_the_pads_feel_it(structures):
    cfg = BlockJoinConfig()
    env = BlockJoinEnv(structures, cfg)
    obs, info = env.reset(seed=3, options={"structure": 0})
    assert env.observation_space.contains(obs)
    b = obs["blocks"]
    assert info["lift_m"] > cfg.lift_m  # the interlocking placements slide down beside block 1
    assert abs(b[2] - info["lift_m"]) < 0.003  # the tracked height error (0.5 mm noise)
    assert np.all(np.abs(b[:2]) < cfg.start_xy_m + 0.003)
    assert np.all(np.abs(b[6:9]) < 0.003)  # block 1 where the design puts it
    reference = DigitRenderer(cfg.cell.tactile).reference().astype(int)
    assert np.abs(obs["tactile"].astype(int) - reference).mean() > 1.0  # both pads press the block


def test_the_configuration_and_the_structures_are_validated(structures):
    with pytest.raises(ConfigError, match="tactile"):
        BlockJoinConfig(cell=replace(BlockJoinConfig().cell, tactile=None))
    with pytest.raises(ConfigError, match="> 0"):
        BlockJoinConfig(episode_s=0.0)
    with pytest.raises(ConfigError, match="at least one"):
        BlockJoinEnv([])
    env = BlockJoinEnv(structures)
    with pytest.raises(ConfigError, match="outside"):
        env.reset(seed=0, options={"structure": len(structures)})


def test_the_joining_structures_need_the_block_to_slide_down_beside_the_first(structures):
    cfg = BlockJoinConfig()
    for s in structures:
        blk = s.block_model
        assert engagement_m(blk, s, 0.0) == 0.0  # at the goal no box of block 2 stands over block 1's
        assert engagement_m(blk, s, 0.007) > 0.02  # a few millimetres off, one does (a cell's height)
        assert s.clearance_m == pytest.approx(cfg.clearance_m)


def test_the_contact_penalty_is_zero_at_the_goal_and_above_and_grows_with_a_sideways_error(structures):
    s = structures[0]
    geometry = box_sets(s.block_model, s)
    up = engagement_m(s.block_model, s, 0.007) + 0.002
    d = np.array([[0, 0, 0], [0.004, 0.0, 0.010], [0.004, 0.0, up], [0.002, 0, 0.010], [0.004, 0, 0.010]])
    pen = wall_overlap(geometry, d, np.zeros(len(d)), 0.0008)
    assert pen[0] == 0.0 and pen[2] == 0.0
    assert pen[1] > 0.0 or wall_overlap(geometry, d * [-1, 1, 1], np.zeros(len(d)), 0.0008)[1] > 0.0
    both = wall_overlap(geometry, np.array([[0.003, 0.003, 0.01], [-0.003, -0.003, 0.01]]), np.zeros(2), 8e-4)
    assert both.max() > 0.0
    lowered = np.tile([0.0, 0.0, 0.01], (2, 1))
    turned = wall_overlap(geometry, lowered, np.radians([0.0, 10.0]), 0.0008)
    assert turned[0] == 0.0 and turned[1] > 0.0


def test_the_scripted_joiner_joins_and_is_blind_without_the_tracker(structures):
    cfg = BlockJoinConfig()
    env = BlockJoinEnv(structures, cfg)
    finals = [_episode(env, ScriptedJoiner(cfg), 10 + i, i)[0] for i in range(3)]
    assert sum(f["joined"] for f in finals) >= 2, finals
    blind = replace(cfg, tracker=TrackerConfig(blind=True))
    env_blind = BlockJoinEnv(structures, blind)
    finals = [_episode(env_blind, ScriptedJoiner(blind), 10 + i, i)[0] for i in range(3)]
    assert not any(f["joined"] for f in finals), finals


def test_a_timed_out_episode_releases_and_reports(structures):
    cfg = replace(BlockJoinConfig(), episode_s=0.4)
    env = BlockJoinEnv(structures, cfg)
    fin, steps = _episode(env, lambda _obs: np.zeros(5, dtype=np.float32), 1, 0)
    assert steps == cfg.steps
    assert not fin["joined"] and fin["held_height_error_m"] > 0.002  # it never went down
    assert fin["steps"] == cfg.steps


@pytest.fixture(scope="module")
def shipped_model():
    from jigless.bench.seed002_tactile import Seed002TactileOptions, model_path
    from jigless.learning.tactile_model import TactileModel

    path = model_path(Seed002TactileOptions())
    if not (path / "model").is_dir():
        pytest.skip(f"no shipped tactile model at {path}")
    return TactileModel.load(path / "model")


def test_cem_over_the_shipped_model_joins_seeing_and_fails_with_the_tracker_blind(structures, shipped_model):
    cfg = BlockJoinConfig()
    runs = {}
    for name, c in (("seeing", cfg), ("blind", replace(cfg, tracker=TrackerConfig(blind=True)))):
        env = BlockJoinEnv(structures, c)
        finals = []
        for i in range(3):
            ctl = CEMJoiner(
                shipped_model,
                structures[i],
                env.block,
                c,
                CEMJoinConfig(contact_weight=10.0),
                np.random.default_rng(i),
            )
            finals.append(_episode(env, ctl, 20 + i, i)[0])
        runs[name] = finals
    assert sum(f["joined"] for f in runs["seeing"]) >= 2, runs["seeing"]
    assert not any(f["joined"] for f in runs["blind"]), runs["blind"]


def test_the_collected_data_has_the_training_format(tmp_path):
    from jigless.training.tactile_data import TactileDataConfig, collect
    from jigless.training.tactile_train import load_tactile_data

    rec = collect(tmp_path, TactileDataConfig(steps=120, demos=2, n_structures=4, seed=DEV_SEED))
    assert rec["samples"] >= 120 and rec["demonstrations"] == 2
    data = np.load(tmp_path / "data.npz")
    n = len(data["episode"])
    assert data["tactile"].shape[1:] == (2, 48, 32, 3) and data["tactile"].dtype == np.uint8
    assert data["robot"].shape == (n, 5) and data["blocks"].shape == (n, 9) and data["action"].shape == (n, 4)
    assert np.all(np.diff(data["episode"]) >= 0)  # contiguous, in order
    assert np.all(np.abs(data["action"]) <= 1.0)
    assert len(json.loads(str(data["channels"]))) == 14
    load_tactile_data(tmp_path / "data.npz")  # the trainer accepts it
    assert json.loads((tmp_path / "data.json").read_text())["samples"] == rec["samples"]


def test_the_bench_runs_the_controllers_on_the_same_starts(tmp_path, shipped_model):
    from jigless.bench.seed002_tactile import Seed002TactileOptions, seed002_tactile_bench

    o = Seed002TactileOptions(trials=2, seed=DEV_SEED, variants="cem_contact,scripted", out=tmp_path)
    s = seed002_tactile_bench(o)
    assert set(s["controllers"]) == {"cem_contact", "scripted"}
    for r in s["controllers"].values():
        assert r["trials"] == 2 and 0 <= r["joined"] <= 2 and r["decision_ms_mean"] > 0
    rows = [json.loads(x) for x in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert len(rows) == 4
    assert (tmp_path / "figure13.png").is_file()
    assert any((tmp_path / f"strip_{k}.png").is_file() for k in ("success", "failure"))
    with pytest.raises(ConfigError, match="unknown controller"):
        seed002_tactile_bench(replace(o, variants="cem,nothing"))


def test_train_tactile_model_on_missing_data_is_one_clear_line(tmp_path):
    from conftest import run_cli

    r = run_cli("train", "tactile-model", "--data", tmp_path / "nothing", "--out", tmp_path / "run")
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "data.npz" in r.stderr
    r = run_cli("bench", "seed002-tactile", "--model", tmp_path / "none", "--out", tmp_path / "b")
    assert r.returncode == 1 and "no tactile model" in r.stderr and len(r.stderr.strip().splitlines()) == 1
