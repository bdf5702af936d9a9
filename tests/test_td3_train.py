"""Seed 002's TD3 trainer (SB3) and its bench: the learning-rate schedule, learning, checkpoints and resume,
the evaluation's Figure 9 figures, the CLI; on a fast point-mass stand-in for the block placer (same action
space, ``options={"structure": i}`` resets and ``info["final"]`` keys), and once on the real environment."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

from jigless.errors import ConfigError
from jigless.training import td3_eval as e
from jigless.training import td3_setup
from jigless.training import td3_train as t
from jigless.training.td3_eval import FIG9_KEYS, FINAL_KEYS, eval_envs, evaluate, summarize

HORIZON = 10
STEP_M = 0.05


def goals(n: int, seed: int) -> list[tuple[float, float, float]]:
    """``n`` goal positions [m] (the stand-in's "structures")."""
    return [tuple(g) for g in np.random.default_rng(seed).uniform(-0.2, 0.2, (n, 3))]


class FakePlaceEnv(gym.Env):
    """A point mass moved by the first three of the 7 actions (``STEP_M`` per step at full action) towards
    the structure's goal, for ``HORIZON`` steps. Reward: −distance/0.1 − effort; ``info["final"]`` at the end:
    cost = min(distance/0.2, 1) + mean effort, as the real environment's keys."""

    def __init__(self, structures=None, config=None):
        self.structures = list(structures) if structures is not None else goals(64, 0)
        low = np.array([-1.0] * 6 + [0.0], dtype=np.float32)
        self.action_space = gym.spaces.Box(low, np.ones(7, dtype=np.float32), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (7,), dtype=np.float32)

    def _obs(self):
        return np.concatenate([self.p, self.goal - self.p, [self.t / HORIZON]]).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options and "structure" in options:
            i = int(options["structure"])
        else:
            i = int(self.np_random.integers(len(self.structures)))
        self.goal = np.asarray(self.structures[i], dtype=np.float64)
        self.p = self.np_random.uniform(-0.01, 0.01, 3)
        self.t, self.costs = 0, []
        return self._obs(), {"structure": i}

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), self.action_space.low, self.action_space.high)
        self.p = self.p + STEP_M * a[:3]
        self.t += 1
        d = float(np.linalg.norm(self.p - self.goal))
        self.costs.append(0.01 + 0.01 * float(np.sum(a[3:6] ** 2)))
        done = self.t >= HORIZON
        info = {}
        if done:
            pose = min(d / 0.2, 1.0)
            info["final"] = {
                "cost": pose + float(np.mean(self.costs)),
                "position_error_m": d,
                "orientation_error_deg": 0.0,
                "first_block_displacement_m": 0.0,
                "pose_cost": pose,
            }
        return self._obs(), -d / 0.1 - self.costs[-1], done, False, info


def fake_source(n_eval: int = 32) -> e.EnvSource:
    return e.EnvSource(
        make=FakePlaceEnv,
        train_kwargs={"structures": goals(500, 1)},
        eval_kwargs={"structures": goals(n_eval, 2)},
        n_eval=n_eval,
        info={"id": "fake", "n_eval": n_eval},
    )


SMALL = {
    "net_arch": (64, 64),
    "batch_size": 64,
    "buffer_size": 10_000,
    "gamma": 0.9,
    "learning_starts": 200,
    "reward_scale": 1.0,
    "lr0": 1e-2,
    "gradient_steps": 2,
    "eval_every": 1000,
    "eval_episodes": 32,
    "checkpoint_every": 1000,
    "start_method": "fork",
    "demo_episodes": 0,
}
"""A configuration the stand-in learns in 2 000 steps (the paper's schedule from a larger initial rate)."""


class Homing:
    """A scripted policy for the stand-in: full speed towards the goal, stop on it."""

    def predict(self, obs, deterministic=True):
        obs = np.asarray(obs)
        act = np.zeros((len(obs), 7), dtype=np.float32)
        act[:, :3] = np.clip(obs[:, 3:6] / STEP_M, -1.0, 1.0)
        return act, None


def test_the_learning_rate_is_the_papers_step_decay():
    assert pytest.approx(10**-4.5) == t.LR0
    for done in (0.0, 0.1, 0.399):
        assert t.paper_lr(done) == pytest.approx(10**-4.5)
    for k, m in enumerate((0.4, 0.6, 0.8, 0.9, 0.95), start=1):
        assert t.paper_lr(m) == pytest.approx(10**-4.5 / math.sqrt(10) ** k)
        assert t.paper_lr(m - 1e-6) == pytest.approx(10**-4.5 / math.sqrt(10) ** (k - 1))
    assert t.paper_lr(1.0) == pytest.approx(10**-7)
    # SB3 passes progress_remaining = 1 − steps/total; a milestone's own step already decays
    sched, total = t.StepDecay(), 12_000_000
    for k, m in enumerate((0.4, 0.6, 0.8, 0.9, 0.95), start=1):
        step = round(m * total)
        assert sched(1.0 - step / total) == pytest.approx(10**-4.5 / math.sqrt(10) ** k)
        assert sched(1.0 - (step - 1) / total) == pytest.approx(10**-4.5 / math.sqrt(10) ** (k - 1))


def test_the_untrained_actor_holds_the_block_closed_and_still_and_its_target_agrees(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([FakePlaceEnv])
    obs = np.random.default_rng(0).normal(0, 1, (256, 7)).astype(np.float32)
    grip = {}
    for init in (0.98, None):
        model = td3_setup.new_model(t.TD3Config(**{**SMALL, "grip_closed_init": init}), env, tmp_path)
        act, _ = model.predict(obs, deterministic=True)
        grip[init] = act[:, 6]
        if init is not None:  # init_still: the joints start at rest
            assert np.allclose(act[:, :6], 0.0)
        with_target = model.actor_target(torch_tensor(obs)).detach().numpy()[:, 6]
        assert np.allclose(model.actor(torch_tensor(obs)).detach().numpy()[:, 6], with_target)
    assert np.all(grip[0.98] > 0.95)  # closed for every observation
    assert 0.3 < float(np.mean(grip[None])) < 0.7  # SB3's own: half open on average
    with pytest.raises(ConfigError):
        t.TD3Config(grip_closed_init=1.0)


def test_reward_scale_scales_what_the_learner_sees_and_not_what_the_monitor_logs():
    envs = [td3_setup.train_env(FakePlaceEnv, {}, scale) for scale in (1.0, 10.0)]
    for env in envs:
        env.reset(seed=3)
    act = np.full(7, 0.3, dtype=np.float32)
    for _ in range(HORIZON):
        (_, r1, *_), (_, r10, _, _, info) = (env.step(act) for env in envs)
        assert r10 == pytest.approx(10 * r1)
    assert info["episode"]["r"] == pytest.approx(envs[0].get_wrapper_attr("get_episode_rewards")()[-1])


def torch_tensor(x):
    import torch

    return torch.as_tensor(x)


def test_an_evaluation_runs_one_seeded_episode_per_structure_whatever_the_workers(tmp_path):
    src = fake_source(9)
    results = []
    for n_envs in (1, 2, 3):
        envs = eval_envs(src.make, src.eval_kwargs, n_envs, "fork")
        try:
            results.append(evaluate(Homing(), envs, 9, base_seed=5))
        finally:
            envs.close()
    assert results[0] == results[1] == results[2]
    assert all(set(f) == set(FINAL_KEYS) for f in results[0])
    env = FakePlaceEnv(**src.eval_kwargs)  # episode 4 by hand: structure 4, seed 5·1 000 003 + 4
    obs, _ = env.reset(seed=5 * 1_000_003 + 4, options={"structure": 4})
    for _ in range(HORIZON):
        obs, _r, _term, _trunc, info = env.step(Homing().predict(obs[None])[0][0])
    assert info["final"] == results[0][4]
    s = summarize(results[0])
    assert set(FIG9_KEYS) <= set(s)
    assert s["cost_p5"] <= s["cost_mean"] <= s["cost_p95"]
    assert s["success_rate_8mm"] == 1.0 and s["episodes"] == 9
    with pytest.raises(ConfigError):
        summarize([])


def test_a_short_td3_run_lowers_the_cost_and_writes_figure9(tmp_path):
    out = tmp_path / "run"
    meta = t.train_td3(t.TD3Config(total_steps=2000, seed=0, **SMALL), fake_source(), out)
    curves = meta["curves"]
    assert [r["step"] for r in curves] == [0, 1000, 2000]
    assert all(set(FIG9_KEYS) <= set(r) for r in curves)
    untrained, final = curves[0]["cost_mean"], curves[-1]["cost_mean"]
    assert final < 0.5 * untrained, (untrained, final)  # (measured 0.08–0.15 from ~0.90 on seeds 0–3)
    assert meta["train_steps"] == 2000 and meta["train_wall_s"] > 0
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert rows == json.loads(json.dumps(curves))
    assert (out / "fig9.png").stat().st_size > 10_000
    assert list((out / "tb").rglob("events.out.tfevents.*"))
    saved = json.loads((out / "td3_blockplace.json").read_text())
    assert saved["final"]["step"] == 2000 and saved["config"]["td3"]["total_steps"] == 2000
    from stable_baselines3 import TD3

    policy = TD3.load(out / "td3_blockplace.zip", device="cpu")
    envs = eval_envs(FakePlaceEnv, fake_source().eval_kwargs, 2, "fork")
    try:
        again = summarize(evaluate(policy, envs, 32, base_seed=1))  # the training's eval seed
    finally:
        envs.close()
    # the model written is the validation's best after step 0 (select_best), and its figures are its own
    learned = [r for r in curves if r["step"] > 0]
    best = min(learned, key=lambda r: (r["position_error_mm_mean"], r["cost_mean"]))
    assert saved["selected"] == json.loads(json.dumps(best))
    assert again["cost_mean"] == best["cost_mean"]
    zipped, record = t.export_policy(out, tmp_path / "weights")
    assert zipped.name == "td3_blockplace.zip" and record.exists()


class Interrupt(Exception):
    pass


def test_a_killed_run_resumes_from_its_checkpoint_to_the_same_total_on_the_same_schedule(tmp_path):
    out = tmp_path / "run"
    small = {**SMALL, "net_arch": (32, 32), "learning_starts": 100, "gradient_steps": 1}
    cfg = t.TD3Config(
        total_steps=1200,
        eval_every=300,
        checkpoint_every=300,
        eval_episodes=8,
        **{k: v for k, v in small.items() if k not in ("eval_every", "checkpoint_every", "eval_episodes")},
    )

    def kill(step, _fields):
        if step >= 700:
            raise Interrupt

    with pytest.raises(Interrupt):
        t.train_td3(cfg, fake_source(), out, progress=kill)
    assert [s for s, _ in t.checkpoints(out)] == [600]
    (out / "checkpoints" / ".tmp-step-000000000900").mkdir()  # a checkpoint torn by the kill
    (out / "checkpoints" / ".tmp-step-000000000900" / "model.zip").write_bytes(b"torn")
    with pytest.raises(ConfigError, match="--resume"):
        t.train_td3(cfg, fake_source(), out)
    with pytest.raises(ConfigError, match="total_steps"):
        t.train_td3(replace(cfg, total_steps=2400), fake_source(), out, resume=True)

    seen: list[tuple[int, float]] = []
    meta = t.train_td3(cfg, fake_source(), out, resume=True, progress=lambda s, f: seen.append((s, f["lr"])))
    assert meta["train_steps"] == 1200
    assert [r["step"] for r in meta["curves"]] == [0, 300, 600, 900, 1200]
    assert seen[0][0] == 602  # it went on from the checkpoint's step
    # the rate of each update is the schedule's at the steps done of the whole run (not of what was left)
    for step, lr in seen[2:]:
        assert lr == pytest.approx(t.paper_lr((step - 2) / 1200, lr0=cfg.lr0)), step
    assert {round(lr, 12) for _s, lr in seen} >= {round(cfg.lr0 * 10**-1, 12), round(cfg.lr0 * 10**-2.5, 12)}
    assert [s for s, _ in t.checkpoints(out)] == [1200]
    assert not list((out / "checkpoints").glob(".tmp-*"))
    rows = [json.loads(line)["step"] for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert rows == [0, 300, 600, 900, 1200]


def test_the_train_td3_command_trains_resumes_and_exports(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from jigless.cli import app

    monkeypatch.setattr(e, "source_from_info", lambda _info: fake_source(8))
    small = {**SMALL, "net_arch": [32, 32], "learning_starts": 100, "gradient_steps": 1}
    (tmp_path / "cfg.json").write_text(json.dumps({"td3": small}))
    out = tmp_path / "run"
    args = [
        "train",
        "td3",
        "--steps",
        "400",
        "--eval-every",
        "200",
        "--eval-episodes",
        "8",
        "--out",
        str(out),
    ]
    r = CliRunner().invoke(app, [*args, "--config", str(tmp_path / "cfg.json"), "--seed", "3"])
    assert r.exit_code == 0, r.output
    assert "TD3 after 400 steps" in r.output
    assert (out / "td3_blockplace.zip").exists() and (out / "fig9.png").exists()
    saved = json.loads((out / "config.json").read_text())
    assert saved["td3"]["seed"] == 3 and saved["td3"]["net_arch"] == [32, 32]
    r = CliRunner().invoke(
        app, ["train", "td3", "--out", str(out), "--resume", "--export", str(tmp_path / "w")]
    )
    assert r.exit_code == 0, r.output
    assert (tmp_path / "w" / "td3_blockplace.json").exists()


def test_bench_seed002_without_a_policy_is_one_error_line(tmp_path, monkeypatch, capsys):
    from jigless.cli import main

    monkeypatch.setenv("JIGLESS_WEIGHTS", str(tmp_path))
    with pytest.raises(SystemExit) as e:
        main(["bench", "seed002", "--out", str(tmp_path / "b")])
    assert e.value.code != 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: no TD3 policy at ")
    assert "td3_blockplace.zip" in err


@pytest.mark.slow
def test_a_short_td3_run_lowers_the_cost_on_the_8mm_block_placing_task(tmp_path):
    """20 000 steps (~3.5 min on 2 cores) on the 8 mm-clearance task. The final pose cost φ_f (the paper's
    main term) falls on every seed tried (0.69→0.49, 0.56→0.44, 0.58→0.45 on seeds 0–2); the whole cost
    also carries the release and jerk penalties, which an early policy that knocks the blocks can raise
    (0.64→0.86 on seed 2), so this short run is held to φ_f and the position error."""
    src = e.block_place_source(n_train=200, n_test=32)
    assert src.train_kwargs["config"].clearance_m == pytest.approx(0.008)
    cfg = t.TD3Config(
        total_steps=20_000,
        learning_starts=2_000,
        lr0=1e-3,
        eval_every=10_000,
        eval_episodes=32,
        checkpoint_every=10_000,
        buffer_size=20_000,
        net_arch=(256, 256),
        reward_scale=1.0,
        demo_episodes=0,  # (TD3 from scratch, the paper's protocol)
        select_best=False,
    )
    meta = t.train_td3(cfg, src, tmp_path / "run")
    untrained, final = meta["curves"][0], meta["curves"][-1]
    assert final["pose_cost_mean"] < untrained["pose_cost_mean"] - 0.05, (untrained, final)
    assert final["position_error_mm_mean"] < untrained["position_error_mm_mean"], (untrained, final)


def test_bench_seed002_evaluates_the_shipped_policy_and_the_servo_on_both_sets(tmp_path):
    from jigless.cli import main

    out = tmp_path / "b"
    try:
        main(["bench", "seed002", "--episodes", "4", "--seed", "7", "--out", str(out), "--no-replays"])
    except SystemExit as ex:
        assert ex.code in (0, None)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["sets"]) == {"test", "held_out", "servo_held_out"}
    assert all(summary["sets"][k]["episodes"] == 4 for k in summary["sets"])
    assert summary["position_error_mm_mean"] == summary["sets"]["held_out"]["position_error_mm_mean"]
    rows = [json.loads(x) for x in (out / "trials.jsonl").read_text().splitlines()]
    assert len(rows) == 12 and {r["set"] for r in rows} == set(summary["sets"])
    assert "the servo alone" in (out / "results.md").read_text()
    from jigless.runs.replay import replay

    for line in (4, 8):  # a held-out episode of the policy, and of the servo alone
        again = replay(out, line)
        assert again.kind == "td3" and again.matches, (again.record, again.result)  # the bench's actions
    assert "Failure gallery" in (out / "report.html").read_text()
