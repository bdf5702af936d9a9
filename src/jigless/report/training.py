"""The report of a training run directory (what ``jigless train ...`` writes): its learning curves, its
final figures, its checkpoints and — for the block placer (TD3) — a film of the greedy policy of the last
checkpoint on a validation structure.

Every trainer leaves its own logs (:data:`LOGS`); the curves are the figures the trainer drew
(``learning.png``, ``fig9.png``, ``figure13.png``), redrawn here from its logs where it left none.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from jigless.report.page import Page, esc

LOGS = ("episodes.csv", "metrics.json", "metrics.jsonl", "losses.json", "validation.csv")
"""Files that make a directory a training run."""
MODEL_SUFFIXES = (".pt", ".zip")
POLICY_FPS = 15.0
"""The block placer's control rate [Hz]: one frame per action."""


def is_training_run(run_dir: Path) -> bool:
    return any((run_dir / f).exists() for f in LOGS)


def training_page(run_dir: Path, film: bool = True, tick: Callable[[str], None] | None = None) -> Page:
    """The page of ``run_dir`` (see the module's note)."""
    page = Page(f"jigless training run: {run_dir.name}")
    cfg = run_dir / "config.json"
    if cfg.exists():
        page.section("config", "Settings")
        page.raw(f"<pre>{esc(cfg.read_text())}</pre>")
    page.section("curves", "Learning curves")
    pngs = sorted(run_dir.glob("*.png"))
    for p in pngs:
        page.image(p.read_bytes(), p.stem)
    if not pngs:
        fig = _curve_from_logs(run_dir)
        if fig is None:
            page.text("The run left no curve and no log to draw one from.")
        else:
            page.figure(fig, "learning curve")
    _metrics(page, run_dir)
    _checkpoints(page, run_dir)
    if film:
        _policy_film(page, run_dir, tick)
    return page


def _curve_from_logs(run_dir: Path) -> Any | None:
    import matplotlib.pyplot as plt

    from jigless.training.td3_checkpoints import read_metrics

    rows = read_metrics(run_dir / "metrics.jsonl")
    if rows and "step" in rows[0]:
        keys = [k for k in ("cost_mean", "position_error_mm_mean") if k in rows[0]]
        fig, axes = plt.subplots(1, max(1, len(keys)), figsize=(10, 3.2), squeeze=False)
        for ax, k in zip(axes[0], keys, strict=False):
            ax.plot([r["step"] for r in rows], [r[k] for r in rows], marker="o")
            ax.set_xlabel("environment steps")
            ax.set_title(k)
        return fig
    f = run_dir / "episodes.csv"
    if f.exists():
        with f.open() as fh:
            rew = [float(r["reward"]) for r in csv.DictReader(fh) if r.get("reward")]
        if rew:
            fig, ax = plt.subplots(figsize=(8, 3))
            w = max(1, min(25, len(rew) // 5))
            ax.plot(np.convolve(rew, np.ones(w) / w, mode="valid"))
            ax.set_xlabel("episode")
            ax.set_title(f"reward (moving mean of {w})")
            return fig
    return None


def _metrics(page: Page, run_dir: Path) -> None:
    from jigless.training.td3_checkpoints import read_metrics

    final: dict[str, Any] = {}
    if (run_dir / "metrics.json").exists():
        final = json.loads((run_dir / "metrics.json").read_text())
    elif rows := read_metrics(run_dir / "metrics.jsonl"):
        final = rows[-1]
    scalars = {k: v for k, v in final.items() if isinstance(v, int | float | str)}
    if scalars:
        page.section("metrics", "Final figures")
        page.table(
            ["measure", "value"], [[k, f"{v:.4g}" if isinstance(v, float) else v] for k, v in scalars.items()]
        )


def _checkpoints(page: Page, run_dir: Path) -> None:
    files = [p for p in sorted(run_dir.rglob("*")) if p.is_file() and p.suffix in MODEL_SUFFIXES]
    page.section("checkpoints", "Checkpoints and models")
    if not files:
        page.text("No checkpoint or model file in the run directory.")
        return
    rows: list[list[object]] = []
    for p in files:
        st = p.stat()
        when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(st.st_mtime))
        rows.append([str(p.relative_to(run_dir)), f"{st.st_size / 1e6:.2f} MB", when])
    page.table(["file", "size", "written"], rows)


def last_policy(run_dir: Path) -> Path | None:
    """The block placer's newest policy in ``run_dir``: the final one, else the last checkpoint's, else
    the best evaluation's."""
    from jigless.training.td3_checkpoints import POLICY_NAME, checkpoints

    if (run_dir / f"{POLICY_NAME}.zip").exists():
        return run_dir / f"{POLICY_NAME}.zip"
    found = checkpoints(run_dir)
    if found:
        return found[-1][1] / "model.zip"
    best = run_dir / "best.zip"
    return best if best.exists() else None


def _policy_film(page: Page, run_dir: Path, tick: Callable[[str], None] | None) -> None:
    cfg_file = run_dir / "config.json"
    record = json.loads(cfg_file.read_text()) if cfg_file.exists() else {}
    env = record.get("env", {})
    policy = last_policy(run_dir) if "id" in env else None
    page.section("policy", "The greedy policy")
    metrics = (
        json.loads((run_dir / "metrics.json").read_text()) if (run_dir / "metrics.json").exists() else {}
    )
    if policy is None and metrics.get("run", {}).get("kind") in ("grasp", "place"):
        if not metrics.get("product_path"):
            page.text("This run does not name its product (trained before runs recorded it): no film.")
            return
        out = run_dir / "replays" / "policy.mp4"
        outcome, still = film_q_policy(run_dir, metrics, out)
        page.video(out, outcome, poster=still)
        if tick is not None:
            tick("policy")
        return
    if policy is None:
        page.text(
            "Films are made of policies (the TD3 block placer, the grasp and place Q-networks); this run "
            "trained none."
        )
        return
    out = run_dir / "replays" / "policy.mp4"
    outcome, still = film_policy(policy, env, out)
    page.video(out, f"{policy.relative_to(run_dir)} on a validation structure: {outcome}", poster=still)
    if tick is not None:
        tick("policy")


Q_FILM_EPISODES = 3
"""A grasp or place run's film: this many greedy decisions on the training's end-of-run test episodes."""


def film_q_policy(run_dir: Path, metrics: dict[str, Any], out: Path) -> tuple[str, bytes]:
    """Film the grasp or place Q-network of ``run_dir`` — its last checkpoint's, else the saved model —
    deciding greedily (as the skill does) on :data:`Q_FILM_EPISODES` of the test episodes the trainer
    drew at its end; returns the caption and a PNG of the last frame."""
    import numpy as np
    import torch

    from jigless.cad import analyze, read_step
    from jigless.runs.replay import open_video
    from jigless.sim.recording import Recorder, png
    from jigless.training.q_train import TEST_STREAM, QTrainRun, env_and_learner, skill_decision
    from jigless.training.td3_eval import dataclass_from_dict

    run = dataclass_from_dict(QTrainRun, metrics["run"])
    product = read_step(metrics["product_path"])
    env, learner, run = env_and_learner(product, analyze(product), run)
    ckpt = run_dir / "checkpoint.pt"
    source = ckpt if ckpt.exists() else run_dir / f"{run.kind}.pt"
    blob = torch.load(source, map_location="cpu", weights_only=False)
    learner.net.load_state_dict(blob["net"])
    learner.net.eval()
    sink = open_video(out, 16.0)
    rec = Recorder(sink, fps=8.0, title=f"{run_dir.name} | greedy {run.kind} policy ({source.name})")
    rewarded, last = 0, None
    try:
        rec.attach(env.world, env.cfg.assembly_area, env.cell, Q_FILM_EPISODES)
        for k in range(Q_FILM_EPISODES):
            env.cell.observer = None  # (the staging is not filmed)
            env.np_random = np.random.default_rng([run.seed, TEST_STREAM + k])
            _obs, info = env.reset()
            rec.begin_step(k, str(info.get("case", run.kind)))
            env.cell.observer = rec
            _obs, r, _d, _t, _i = env.step(skill_decision(env, learner, info))
            rewarded += int(float(r) > 0)
            last = rec.render(f"episode {k + 1}: reward {float(r):.2f}")
            for _ in range(8):
                sink(last)
    finally:
        sink(None)
        rec.close()
        env.close()
    still = png(last) if last is not None else b""
    what = f"the greedy {run.kind} policy of {source.name}: {rewarded} of {Q_FILM_EPISODES} test episodes"
    what += " rewarded"
    return what, still


def film_policy(policy: Path, env_info: dict[str, Any], out: Path) -> tuple[str, bytes]:
    """Run the SB3 ``policy`` deterministically for one episode of its environment (``env_info``: a TD3
    run's ``config.json["env"]``) on the first validation structure, filmed into ``out``; returns what
    the episode's final record says and a PNG of its last frame."""
    from stable_baselines3 import TD3

    from jigless.envs.block_place import BlockPlaceConfig, validation_structures
    from jigless.runs.block_episode import film_episode
    from jigless.runs.replay import open_video
    from jigless.sim.recording import png
    from jigless.training.td3_eval import dataclass_from_dict, make_env

    cfg = dataclass_from_dict(BlockPlaceConfig, env_info.get("config", {}))
    env = make_env(env_info["id"], {"structures": validation_structures(cfg, 1), "config": cfg})
    model = TD3.load(policy, device="cpu")
    sink = open_video(out, POLICY_FPS)
    try:
        ep = film_episode(
            env, lambda obs: model.predict(obs, deterministic=True)[0], 0, 0, sink, cfg.cell.control_hz
        )
    finally:
        sink(None)
        env.close()
    final = ep.final
    if not final:
        return "the episode ended without a final record", png(ep.last)
    nan = float("nan")
    return (
        f"position error {1e3 * final.get('position_error_m', nan):.1f} mm, "
        f"orientation error {final.get('orientation_error_deg', nan):.1f}°, cost {final.get('cost', nan):.3f}"
    ), png(ep.last)
