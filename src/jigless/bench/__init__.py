"""Benchmarks, one module each, behind one generic command: ``jigless bench NAME``.

Add a bench by writing its module (options, run, tables: :class:`~jigless.bench.base.Bench`, exported as
``BENCH``) and one line here.
"""

from __future__ import annotations

import importlib

from jigless.bench.base import Bench
from jigless.errors import UnknownNameError

BENCHES: dict[str, str] = {
    "bridge-fuzz": "jigless.bench.bridge_fuzz",
    "bridge-load": "jigless.bench.bridge_load",
    "cycle-time": "jigless.bench.cycle_time",
    "figure8": "jigless.bench.figure8",
    "fuzz-step": "jigless.bench.fuzz_step",
    "insertion": "jigless.bench.insertion",
    "inference": "jigless.bench.inference",
    "scaling": "jigless.bench.scaling",
    "seed000": "jigless.bench.seed000",
    "seed001": "jigless.bench.seed001",
    "seed002": "jigless.bench.seed002",
    "seed002-tactile": "jigless.bench.seed002_tactile",
    "seed003": "jigless.bench.seed003",
    "seed004": "jigless.bench.seed004",
    "sim-speed": "jigless.bench.sim_speed",
    "stn": "jigless.bench.stn",
}
"""Registry: bench name -> the module that defines its ``BENCH`` (imported only when that bench runs)."""


def bench(name: str) -> Bench:
    """The bench ``name``."""
    if name not in BENCHES:
        raise UnknownNameError("bench", name, list(BENCHES))
    b: Bench = importlib.import_module(BENCHES[name]).BENCH
    return b


__all__ = ["BENCHES", "Bench", "bench"]
