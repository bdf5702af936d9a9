"""Campaigns of trials: a local process pool or a Ray cluster, results in trial order whatever the number of
workers or the backend.

The backend is chosen once for the whole program, by ``jigless --backend process|ray [--address ADDR]`` (or
``$JIGLESS_BACKEND`` and ``$JIGLESS_RAY_ADDRESS``), so every command that maps trials — ``assemble``, the
benches, the training sweeps — runs on either without an option of its own. ``process``: spawned local
processes. ``ray``: one Ray task per trial (1 CPU each), at most ``workers`` in flight, on a local Ray
instance of ``workers`` CPUs or on the cluster at ``address`` (``ray start --head`` on one machine, ``ray
start --address HEAD:6379`` on the others; ``auto``: the cluster this machine belongs to). Trials are pure
functions of their job, so the results are the same, trial for trial, on either backend.
"""

from __future__ import annotations

import json
import logging
import os
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from jigless.errors import ConfigError
from jigless.runs.trial import TrialConfig, TrialResult, run_trial

log = logging.getLogger(__name__)

SEED_STRIDE = 1_000_003
"""Trial i of a campaign with seed s runs with seed s·SEED_STRIDE + i."""


def trial_seed(seed: int, index: int) -> int:
    return seed * SEED_STRIDE + index


J = TypeVar("J")
R = TypeVar("R")


BACKENDS = ("process", "ray")
"""The campaign backends."""
BACKEND_ENV, ADDRESS_ENV = "JIGLESS_BACKEND", "JIGLESS_RAY_ADDRESS"
"""The environment variables that choose the backend and the Ray cluster's address."""


def backend() -> tuple[str, str | None]:
    """The configured backend and Ray address (None: a local Ray instance).

    Raises:
        ConfigError: an unknown backend name.
    """
    name = os.environ.get(BACKEND_ENV, "") or "process"
    if name not in BACKENDS:
        raise ConfigError(f"unknown backend {name!r} (${BACKEND_ENV}); valid: {', '.join(BACKENDS)}")
    return name, os.environ.get(ADDRESS_ENV) or None


def _init_worker() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


def _call(fn: Callable[[J], R], job: J) -> R:
    _init_worker()
    return fn(job)


def _ray_map(fn: Callable[[J], R], jobs: Sequence[J], workers: int, address: str | None) -> Iterator[R]:
    """``fn`` over ``jobs`` as Ray tasks, at most ``workers`` in flight, results in job order."""
    try:
        import ray
    except ImportError:
        raise ConfigError("the ray backend needs Ray: pip install 'jigless[cluster]'") from None
    if not ray.is_initialized():
        env = {"env_vars": {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}}
        try:
            ray.init(
                address=address,
                num_cpus=None if address else max(1, workers),
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
                runtime_env=env,
            )
        except (ConnectionError, ValueError, RuntimeError) as e:
            raise ConfigError(f"cannot start or join Ray at {address or 'a local instance'}: {e}") from None
    task: Any = ray.remote(num_cpus=1)(_call)
    inflight: deque[Any] = deque()
    for job in jobs:
        if len(inflight) >= max(1, workers):
            yield ray.get(inflight.popleft())
        inflight.append(task.remote(fn, job))
    while inflight:
        yield ray.get(inflight.popleft())


def map_trials(fn: Callable[[J], R], jobs: Sequence[J], workers: int = 1) -> Iterator[R]:
    """Yield ``fn(job)`` for every job in order, on the configured backend (:func:`backend`): in ``workers``
    spawned processes, or as Ray tasks with at most ``workers`` in flight (``fn`` must be a module-level
    function, jobs picklable)."""
    name, address = backend()
    if name == "ray":
        yield from _ray_map(fn, jobs, workers, address)
        return
    if workers <= 1:
        for j in jobs:
            yield fn(j)
        return
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=_init_worker
    ) as pool:
        yield from pool.map(fn, jobs)


def _one(args: tuple[TrialConfig, int, int]) -> TrialResult:
    cfg, seed, index = args
    return run_trial(cfg, seed, index)


def run_campaign(
    cfg: TrialConfig, trials: int, seed: int, workers: int = 1, indices: Sequence[int] | None = None
) -> Iterator[TrialResult]:
    """Yield the results of ``trials`` trials in index order, run in ``workers`` spawned processes; with
    ``indices``, only those trials of the campaign (each with the seed it has in the whole campaign)."""
    _init_worker()
    todo = range(trials) if indices is None else indices
    yield from map_trials(_one, [(cfg, trial_seed(seed, i), i) for i in todo], workers)


def summarize(
    results: list[TrialResult], plan_parts: list[str], joints: list[tuple[str, str | None]]
) -> dict[str, Any]:
    """Grasp success per part, place & insert success per joint, completion, mean cycle time [s].

    A step that was never reached (an earlier step failed) counts as a failure of that step.
    """
    results = sorted(results, key=lambda r: r.index)  # a resumed run's are appended out of order
    n = len(results)
    grasp = {p: 0 for p in plan_parts}
    place = {p: 0 for p in plan_parts}
    for r in results:
        for o in r.steps:
            grasp[o.part] += int(o.grasp_success)
            place[o.part] += int(o.place_success)
    cycle = [r.cycle_time_s for r in results if r.completed]
    return {
        "trials": n,
        "completion_rate": sum(r.completed for r in results) / n if n else 0.0,
        "grasp_rate": {p: grasp[p] / n for p in plan_parts},
        "place_insert_rate": {(f"{recv}-{p}" if recv else p): place[p] / n for p, recv in joints},
        "mean_cycle_time_s": float(np.mean(cycle)) if cycle else None,
        "errors": sum(r.error is not None for r in results),
    }


def write_json(path: Path, obj: Any) -> None:
    """Write JSON atomically (write a temporary file, then rename): an interrupted run loses nothing."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=True))
    tmp.replace(path)


def append_jsonl(path: Path, obj: Any) -> None:
    """Append one record and make it durable before returning (an interrupted run keeps it)."""
    with path.open("a") as f:
        f.write(json.dumps(obj, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def summary_from_run_dir(run_dir: Path) -> dict[str, Any]:
    """The summary of the trials recorded in ``run_dir/trials.jsonl`` (e.g. of an interrupted run)."""
    from jigless.errors import ConfigError
    from jigless.runs.trial import load

    config = json.loads((run_dir / "config.json").read_text())
    _, plan = load(config["product_path"])
    results = [TrialResult.from_dict(t) for t in read_trials(run_dir / "trials.jsonl")]
    if not results:
        raise ConfigError(f"{run_dir}: no finished trial to summarise")
    joints = [(s.part, s.joint.receiving) for s in plan.steps]
    return summarize(results, [s.part for s in plan.steps], joints)


def read_trials(path: Path, every_line: bool = False) -> list[dict[str, Any]]:
    """The trial records of a ``trials.jsonl``, skipping (with a warning) a line that an interruption cut
    short; a later record of the same trial index replaces an earlier one — or, with ``every_line`` (a
    bench's record, whose configurations share indices), every line in order."""
    lines: list[dict[str, Any]] = []
    by_index: dict[int, dict[str, Any]] = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            log.warning("%s: line %d is cut short (an interrupted run); skipped", path, n)
            continue
        if every_line:
            lines.append(rec)
        else:
            by_index[int(rec["index"])] = rec
    return lines if every_line else [by_index[i] for i in sorted(by_index)]
