"""Seed 002 §3.6: the tactile autoencoder, the transition model, their training and CEM control, on a
synthetic point whose state integrates the actions and whose tactile images show a blob where it is."""

import json

import numpy as np
import pytest
import torch

from jigless.errors import ConfigError
from jigless.learning.cem import CEMConfig, CEMPlanner, shift
from jigless.learning.tactile_model import (
    ObsStats,
    TactileAutoencoder,
    TactileDims,
    TactileModel,
    TactileModelConfig,
    split_episodes,
    window_index,
)
from jigless.training.tactile_train import (
    TactileTrainConfig,
    load_tactile_data,
    tactile_data,
    train_tactile_model,
)

HW = (16, 12)
STEP = 0.01
"""State change per unit action per step [m]."""
OFFSET = np.array([0.02, -0.01, 0.03], np.float32)
"""The synthetic block's offset from the robot [m]."""
MODEL = TactileModelConfig(latent=8, channels=(8, 16), hidden=(128, 128))


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def render(state: np.ndarray) -> np.ndarray:
    """uint8 (…, 2, H, W, 3): left finger a blob at (x, y), right finger a blob at (z, yaw)."""
    s = np.asarray(state, dtype=np.float64)
    h, w = HW
    yy, xx = np.mgrid[0:h, 0:w]

    def blob(u, v):
        cx, cy = (u + 0.25) / 0.5 * (w - 1), (v + 0.25) / 0.5 * (h - 1)
        g = np.exp(-((xx - cx[..., None, None]) ** 2 + (yy - cy[..., None, None]) ** 2) / (2 * 2.0**2))
        return np.stack([g, 0.6 * g, 1.0 - 0.5 * g], -1)

    img = np.stack([blob(s[..., 0], s[..., 1]), blob(s[..., 2], s[..., 3])], -4)
    return (img * 255).round().astype(np.uint8)


def synthetic(episodes: int = 24, steps: int = 60, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    robot, action, ep = [], [], []
    for e in range(episodes):
        x = rng.uniform(-0.1, 0.1, 4)
        a = rng.uniform(-1, 1, 4)
        for _ in range(steps):
            a = np.clip(0.7 * a + 0.6 * rng.standard_normal(4), -1, 1)
            robot.append(x.copy())
            action.append(a.copy())
            ep.append(e)
            x = x + STEP * a
    r = np.asarray(robot, np.float32)
    return {
        "tactile": render(r),
        "robot": r,
        "blocks": r[:, :3] + OFFSET,
        "action": np.asarray(action, np.float32),
        "episode": np.asarray(ep, np.int64),
        "channels": np.asarray(json.dumps(["x", "y", "z", "yaw", "bx", "by", "bz"])),
    }


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    d = tmp_path_factory.mktemp("tactile")
    np.savez(d / "data.npz", **synthetic())
    cfg = TactileTrainConfig(
        model=MODEL,
        ae_epochs=6,
        transition_epochs=30,
        lr=1e-3,
        val_fraction=0.2,
        time_limit_min=2.0,
        patience=None,
    )
    records = []
    summary = train_tactile_model(d / "data.npz", d / "out", cfg, progress=records.append)
    return d / "out", summary, records


def test_training_writes_bundle_losses_and_figure(trained):
    out, summary, records = trained
    assert (out / "model" / "tactile_model.pt").is_file() and (out / "model" / "tactile_model.json").is_file()
    assert (out / "figure13.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    losses = json.loads((out / "losses.json").read_text())
    n = summary["transition"]["epochs"]
    assert n == 30 and summary["autoencoder"]["epochs"] == 6
    for split in ("train", "val"):
        assert sorted(losses["transition"][split]) == ["blocks", "image", "latent", "robot"]
        assert all(len(v) == n and np.all(np.isfinite(v)) for v in losses["transition"][split].values())
    assert len(losses["autoencoder"]["val"]) == 6
    assert [r["stage"] for r in records] == ["autoencoder"] * 6 + ["transition"] * 30
    assert summary["samples"] == 24 * 60 and summary["episodes"] == 24
    assert json.loads((out / "summary.json").read_text())["samples"] == 24 * 60
    assert not list(out.rglob("*.tmp")) and not list(out.rglob("*.part"))


def test_autoencoder_beats_the_mean_image(trained):
    ae = trained[1]["autoencoder"]
    assert ae["val"] < 0.3 * ae["mean_image_val"], ae
    assert ae["train"] < ae["mean_image_val"]


def test_transition_beats_no_change_on_held_out_episodes(trained):
    tr = trained[1]["transition"]
    for g in ("robot", "blocks"):
        assert tr["val"][g] < 0.1 * tr["no_change_val"][g], (g, tr)
    assert tr["val"]["latent"] < tr["no_change_val"]["latent"]


def test_bundle_round_trip_gives_identical_predictions(trained, tmp_path):
    model = TactileModel.load(trained[0] / "model")
    assert model.dims.robot_names == ("x", "y", "z", "yaw") and model.dims.block_names == ("bx", "by", "bz")
    assert model.dims.image_hw == HW and model.obs_dim == 4 + 3 + 2 * 8
    rng = np.random.default_rng(1)
    states = rng.uniform(-0.1, 0.1, (7, 4)).astype(np.float32)
    obs = model.observation(states, states[:, :3] + OFFSET, model.encode(render(states)))
    acts = rng.uniform(-1, 1, (7, 4))
    plans = rng.uniform(-1, 1, (32, 3, 4))
    again = TactileModel.load(model.save(tmp_path / "copy"))
    p1, p2 = model.predict(obs, acts, plans), again.predict(obs, acts, plans)
    assert p1.shape == (32, 3, model.obs_dim) and np.array_equal(p1, p2)
    assert np.array_equal(model.predict(obs, acts[:-1], plans), p1)  # a_t comes from the plans
    assert np.array_equal(model.encode(render(states)), again.encode(render(states)))
    assert model.decode(model.encode(render(states))).shape == (7, 2, *HW, 3)
    # the learned robot channels follow x_{t+k} = x_t + 0.01·Σ a
    true = states[-1] + STEP * np.cumsum(plans, 1)
    assert np.abs(p1[..., model.slices["robot"]] - true).max() < 0.01


def test_windows_never_cross_episodes():
    lengths = [3, 12, 10, 11, 25, 1]
    ep = np.repeat(np.arange(len(lengths)), lengths)
    t = window_index(ep, 7, 3)
    assert len(t) == sum(max(n - 9, 0) for n in lengths)
    for k in range(-6, 4):
        assert np.all(ep[t + k] == ep[t])
    assert np.all(np.diff(t) > 0)


def test_episode_split_is_seeded_and_by_episode():
    ep = np.repeat(np.arange(10), 5)
    tr, va = split_episodes(ep, 0.2, np.random.default_rng(3))
    _, va2 = split_episodes(ep, 0.2, np.random.default_rng(3))
    assert np.array_equal(va, va2) and np.array_equal(tr, ~va)
    assert len(np.unique(ep[va])) == 2 and not set(ep[va]) & set(ep[tr])
    with pytest.raises(ConfigError, match="at least 2 episodes"):
        split_episodes(np.zeros(5, np.int64), 0.2, np.random.default_rng(0))


def test_cem_finds_the_quadratic_optimum():
    target = np.array([[0.3, -0.5], [0.9, 0.0], [-0.2, 0.7]])
    planner = CEMPlanner(CEMConfig(iterations=8, min_std=0.01), 2, np.random.default_rng(0))
    res = planner.solve(lambda x: np.sum((x - target) ** 2, axis=(1, 2)))
    assert np.abs(res.plan - target).max() < 0.05 and res.plan.shape == (3, 2)
    assert res.elite_costs[-1] < res.elite_costs[0]
    outside = np.full((3, 2), 2.0)  # beyond the command box: the optimum is the bound
    plan = planner.plan(lambda x: np.sum((x - outside) ** 2, axis=(1, 2)))
    assert np.all(plan <= 1.0) and np.all(plan > 0.95)
    again = CEMPlanner(CEMConfig(iterations=8, min_std=0.01), 2, np.random.default_rng(0))
    assert np.array_equal(again.plan(lambda x: np.sum((x - target) ** 2, axis=(1, 2))), res.plan)


def test_cem_warm_start_shifts_the_previous_plan():
    prev = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])
    assert np.array_equal(shift(prev), [[0.3, 0.4], [0.5, 0.6], [0.0, 0.0]])
    seen = []

    def cost(x):
        seen.append(x[0].copy())
        return np.zeros(len(x))

    CEMPlanner(CEMConfig(iterations=1), 2, np.random.default_rng(0)).plan(cost, warm=prev)
    assert np.array_equal(seen[0], shift(prev))  # the mean is scored first
    with pytest.raises(ConfigError, match=r"warm plan must be \(3, 2\)"):
        CEMPlanner(CEMConfig(), 2, np.random.default_rng(0)).plan(cost, warm=np.zeros((2, 2)))
    with pytest.raises(ConfigError, match=r"cost_fn returned shape \(3,\)"):
        CEMPlanner(CEMConfig(), 2, np.random.default_rng(0)).plan(lambda x: np.zeros(3))


def _mpc(plan_cost, x0, goal, steps, rng, window=7):
    """Run MPC on the true dynamics; ``plan_cost(history_states, history_actions, goal)`` builds the
    cost function of one decision. Returns the final state."""
    planner = CEMPlanner(CEMConfig(), 4, rng)
    xs, us = [x0.copy()] * window, [np.zeros(4)] * window
    plan = None
    for _ in range(steps):
        plan = planner.plan(plan_cost(np.array(xs[-window:]), np.array(us[-window:]), goal), warm=plan)
        us[-1] = plan[0]  # the action that follows the present state
        xs.append(xs[-1] + STEP * plan[0])
        us.append(np.zeros(4))
    return xs[-1]


def test_cem_with_the_true_model_reaches_the_goal():
    x0, goal = np.zeros(4), np.array([0.08, -0.06, 0.05, 0.0])

    def cost(xs, us, g):
        return lambda p: np.linalg.norm(xs[-1] + STEP * np.cumsum(p, 1) - g, axis=-1).sum(1)

    final = _mpc(cost, x0, goal, 25, np.random.default_rng(0))
    assert np.linalg.norm(final - goal) < 0.1 * np.linalg.norm(x0 - goal)


def test_cem_with_the_learned_model_reaches_the_goal(trained):
    model = TactileModel.load(trained[0] / "model")
    rob, blk = model.slices["robot"], model.slices["blocks"]
    x0, goal = np.array([-0.04, 0.03, 0.0, -0.02]), np.array([0.04, -0.03, 0.05, 0.03])

    def cost(xs, us, g):
        xs32 = xs.astype(np.float32)
        obs = model.observation(xs32, xs32[:, :3] + OFFSET, model.encode(render(xs32)))

        def f(p):
            pred = model.predict(obs, us, p)
            block_err = np.linalg.norm(pred[..., blk] - (g[:3] + OFFSET), axis=-1)
            return (np.linalg.norm(pred[..., rob] - g, axis=-1) + block_err).sum(1)

        return f

    final = _mpc(cost, x0, goal, 30, np.random.default_rng(0))
    assert np.linalg.norm(final - goal) < 0.25 * np.linalg.norm(x0 - goal)  # zero actions: 1.0×


def test_autoencoder_fits_any_image_size():
    ae = TactileAutoencoder((20, 13), MODEL)
    y, z = ae(torch.rand(3, 3, 20, 13))
    assert y.shape == (3, 3, 20, 13) and z.shape == (3, 8)
    with pytest.raises(ConfigError, match="too small"):
        TactileAutoencoder((3, 13), MODEL)


def test_untrained_model_predicts_no_change():
    dims = TactileDims(HW, 4, 3, 4)
    model = TactileModel.create(MODEL, dims, seed=0)
    obs = np.random.default_rng(0).normal(size=(7, model.obs_dim))
    pred = model.predict(obs, np.zeros((7, 4)), np.ones((5, 3, 4)))
    assert np.allclose(pred, obs[-1].astype(np.float32))
    with pytest.raises(ConfigError, match=r"plans must be \(N, 3, 4\)"):
        model.predict(obs, np.zeros((7, 4)), np.ones((5, 2, 4)))
    with pytest.raises(ConfigError, match=r"obs_window must be \(7, 23\)"):
        model.predict(obs[1:], np.zeros((7, 4)), np.ones((5, 3, 4)))
    with pytest.raises(ConfigError, match="expected uint8 images"):
        model.encode(np.zeros((2, 5, 5, 3), np.uint8))
    assert model.slices["blocks"] == slice(4, 7) and model.slices["latent_right"] == slice(15, 23)


def test_obs_stats_floor_constant_channels_and_ignore_episode_boundaries():
    obs = np.array([[0.0, 1.0], [1.0, 1.0], [10.0, 1.0], [11.0, 1.0]])
    st = ObsStats.fit(obs, np.array([0, 0, 1, 1]))
    assert st.delta_std[0] == pytest.approx(1.0) and st.std[1] > 0 and st.delta_std[1] > 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"elites": 0}, r"elites must be in \[1, samples=256\], got 0"),
        ({"elites": 300}, r"elites must be in \[1, samples=256\], got 300"),
        ({"min_std": 0.6}, r"min_std must be in \[0, init_std=0.5\]"),
        ({"init_std": 0.0}, "init_std must be > 0"),
        ({"momentum": 1.0}, r"momentum must be in \[0, 1\)"),
        ({"output": "median"}, "unknown CEM output 'median'; valid: mean, best"),
        ({"iterations": 0}, "samples, iterations and horizon must be ≥ 1"),
    ],
)
def test_cem_config_errors(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        CEMConfig(**kwargs)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: TactileModelConfig(window=0), "window must be ≥ 1, got 0"),
        (lambda: TactileModelConfig(latent=0), "latent must be ≥ 1, got 0"),
        (lambda: TactileTrainConfig(val_fraction=1.0), r"val_fraction must be in \(0, 1\), got 1.0"),
        (lambda: TactileTrainConfig(batch=0), "batch must be ≥ 1, got 0"),
        (lambda: TactileTrainConfig(time_limit_min=0), "time_limit_min must be > 0"),
        (lambda: TactileTrainConfig(ae_steps=0), "ae_steps must be ≥ 1 or None, got 0"),
        (lambda: CEMPlanner(CEMConfig(), 0, np.random.default_rng(0)), "act_dim must be ≥ 1"),
    ],
)
def test_model_and_training_config_errors(make, message):
    with pytest.raises(ConfigError, match=message):
        make()


def _broken(change):
    d = synthetic(episodes=3, steps=12)
    change(d)
    return d


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("action"), "missing arrays action"),
        (lambda d: d.update(robot=d["robot"][:-1]), "arrays have different lengths"),
        (lambda d: d.update(tactile=d["tactile"].astype(np.float32)), "tactile must be uint8"),
        (lambda d: d.update(tactile=d["tactile"][:, :1]), r"tactile must be uint8 \(N, 2, H, W, 3\)"),
        (lambda d: d.update(episode=d["episode"][::-1].copy() % 2), "must be contiguous"),
        (lambda d: d.update(blocks=d["blocks"] * np.nan), "blocks holds non-finite values"),
        (lambda d: d.update(channels=np.asarray('["x"]')), "channels must name the 4 robot and 3 block"),
        (lambda d: d.update(episode=d["episode"].astype(np.float32)), "episode must be an integer"),
    ],
)
def test_bad_data_raises_config_error(change, message):
    with pytest.raises(ConfigError, match=message):
        tactile_data(_broken(change))


def test_bad_files_raise_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read a tactile dataset"):
        load_tactile_data(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ConfigError, match="cannot read a tactile dataset"):
        load_tactile_data(tmp_path / "junk.npz")
    d = synthetic(episodes=3, steps=12)
    del d["robot"]
    np.savez(tmp_path / "partial.npz", **d)
    with pytest.raises(ConfigError, match="missing arrays robot"):
        train_tactile_model(tmp_path / "partial.npz", tmp_path / "out")
    with pytest.raises(ConfigError, match="cannot read a tactile-model bundle"):
        TactileModel.load(tmp_path / "nowhere")
    np.savez(tmp_path / "short.npz", **synthetic(episodes=3, steps=8))
    with pytest.raises(ConfigError, match="no windows of 7\\+3 samples in"):
        train_tactile_model(tmp_path / "short.npz", tmp_path / "out")


def test_training_stops_after_patience_epochs_without_a_better_validation_and_keeps_the_best(tmp_path):
    np.savez(tmp_path / "data.npz", **synthetic(episodes=6, steps=40))
    cfg = TactileTrainConfig(
        model=MODEL, ae_epochs=3, transition_epochs=400, lr=3e-3, time_limit_min=1.0, patience=2
    )
    summary = train_tactile_model(tmp_path / "data.npz", tmp_path / "out", cfg)
    tr = summary["transition"]
    assert tr["epochs"] < 400  # a tiny data set overfits long before
    assert tr["epochs"] == tr["kept_epoch"] + 3  # stopped 2 epochs after the best
    losses = json.loads((tmp_path / "out" / "losses.json").read_text())["transition"]["val"]
    score = np.add(losses["robot"], losses["blocks"])
    assert int(np.argmin(score)) == tr["kept_epoch"]
    assert tr["val"]["robot"] == pytest.approx(losses["robot"][tr["kept_epoch"]])


def test_training_respects_the_time_limit(tmp_path):
    np.savez(tmp_path / "data.npz", **synthetic(episodes=6, steps=40))
    cfg = TactileTrainConfig(model=MODEL, ae_epochs=10_000, transition_epochs=10_000, time_limit_min=0.05)
    summary = train_tactile_model(tmp_path / "data.npz", tmp_path / "out", cfg)
    assert summary["timings_s"]["total"] < 60 * 0.05 + 2.0  # plus the files and the figure
    assert summary["autoencoder"]["epochs"] >= 1 and summary["transition"]["epochs"] >= 1
    assert summary["autoencoder"]["steps"] < 10_000 * 15 and summary["transition"]["steps"] < 10_000 * 8
    assert (tmp_path / "out" / "figure13.png").is_file()
    assert TactileModel.load(tmp_path / "out" / "model").dims.image_hw == HW
