"""A TD3 run directory's files: atomic checkpoints (model, replay buffer, state) and the evaluation log.

A checkpoint is written into ``checkpoints/.tmp-step-N/`` (every file fsynced) and renamed to
``checkpoints/step-N/`` (a directory rename is atomic), then the older ones are removed: a kill at any moment
leaves the previous complete checkpoint, the new one, or both, and at most a temporary directory that the
next start removes. A checkpoint is complete when its ``state.json`` is there.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from jigless.errors import ConfigError

POLICY_NAME = "td3_blockplace"
"""Base name of the final policy (``.zip``, SB3) and its record (``.json``)."""


def checkpoints(out: Path) -> list[tuple[int, Path]]:
    """The complete checkpoints of a run directory, oldest first: (step, directory)."""
    root = out / "checkpoints"
    if not root.is_dir():
        return []
    found = []
    for d in root.iterdir():
        if d.is_dir() and d.name.startswith("step-") and (d / "state.json").exists():
            found.append((int(d.name.removeprefix("step-")), d))
    return sorted(found)


def write_json(path: Path, obj: Any) -> None:
    """Write JSON atomically (a temporary file renamed into place)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=True))
    tmp.replace(path)


def append_jsonl(path: Path, obj: Any) -> None:
    """Append one record and make it durable before returning."""
    with path.open("a") as f:
        f.write(json.dumps(obj, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_checkpoint(model: OffPolicyAlgorithm, out: Path, state: dict[str, Any]) -> Path:
    """Model, replay buffer and ``state`` into ``checkpoints/step-N``, atomically; older ones removed."""
    root = out / "checkpoints"
    root.mkdir(parents=True, exist_ok=True)
    step = int(state["step"])
    final = root / f"step-{step:012d}"
    tmp = root / f".tmp-step-{step:012d}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    model.save(tmp / "model.zip")
    model.save_replay_buffer(tmp / "replay_buffer.pkl")
    (tmp / "state.json").write_text(json.dumps(state, indent=2))
    for f in tmp.iterdir():
        with f.open("rb") as fh:
            os.fsync(fh.fileno())
    _fsync_dir(tmp)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    _fsync_dir(root)
    for _s, old in checkpoints(out):
        if old != final:
            shutil.rmtree(old, ignore_errors=True)
    return final


def clean_partial(out: Path) -> None:
    """Remove the temporary directories of checkpoints a kill interrupted."""
    root = out / "checkpoints"
    if root.is_dir():
        for d in root.glob(".tmp-*"):
            shutil.rmtree(d, ignore_errors=True)


def read_metrics(path: Path) -> list[dict[str, Any]]:
    """The evaluations of a ``metrics.jsonl`` in step order (a line an interruption cut short is dropped)."""
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return sorted(rows, key=lambda r: r["step"])


def keep_metrics_up_to(path: Path, step: int) -> None:
    """Drop the evaluations after ``step`` (those a resumed run will make again), atomically."""
    rows = [r for r in read_metrics(path) if r["step"] <= step]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
    tmp.replace(path)


def check_same_run(out: Path, record: dict[str, Any]) -> None:
    saved = json.loads((out / "config.json").read_text())
    # JSON round trip makes tuples lists: compare like with like
    new = json.loads(json.dumps(record))
    diff = sorted(
        f"{part}.{k}"
        for part in ("td3", "env")
        for k in set(saved.get(part, {})) | set(new[part])
        if saved.get(part, {}).get(k) != new[part].get(k)
    )
    if diff:
        raise ConfigError(
            f"{out} holds a run with other settings ({', '.join(diff)}); resume it with its own"
        )


def export_policy(run_dir: Path, dest: Path) -> tuple[Path, Path]:
    """Copy a finished run's ``td3_blockplace.zip`` and ``.json`` into ``dest`` (the shipped weights:
    ``src/jigless/weights``); returns the two paths."""
    paths = []
    for suffix in (".zip", ".json"):
        src = run_dir / f"{POLICY_NAME}{suffix}"
        if not src.exists():
            raise ConfigError(f"{src} missing: the run in {run_dir} has not finished")
        dest.mkdir(parents=True, exist_ok=True)
        tmp = dest / f"{POLICY_NAME}.tmp{suffix}"
        shutil.copyfile(src, tmp)
        os.replace(tmp, dest / src.name)
        paths.append(dest / src.name)
    return paths[0], paths[1]
