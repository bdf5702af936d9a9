"""What a benchmark is: options, a run that returns a JSON summary, and the tables a person reads.

Each bench module defines one ``BENCH = Bench(...)``; :data:`jigless.bench.BENCHES` names the modules, and
``jigless bench NAME`` is generated from the options dataclass (one command-line option per field, its
help from the field's ``metadata["help"]``), so adding a bench is one file and one registry line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

Progress = Callable[[str], None]
"""Called once per finished unit of work (a trial, a training run) with what it was."""


def option(default: Any, help: str, *, minimum: float | None = None, argument: bool = False) -> Any:
    """A bench option: a dataclass field with its command-line help, lower bound and kind (``argument``: a
    positional argument rather than ``--name``)."""
    meta: dict[str, Any] = {"help": help, "min": minimum, "argument": argument}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Bench:
    """A benchmark.

    Attributes:
        name: the command's name (``jigless bench NAME``).
        help: one line of what it measures.
        options: a frozen dataclass whose fields (all with defaults, made with :func:`option`) are the
            bench's options.
        run: ``run(options, progress) -> summary``: does the work, writes its run directory (where it has
            one) and returns the JSON-serialisable summary.
        tables: ``tables(summary, options)``: what a person reads (rich renderables or plain strings).
        total: ``total(options)``: the number of progress ticks ``run`` will make (None: no bar).
        headline: ``headline(summary, options)``: the one line of its figures the README shows.

    Every bench's options have an ``out`` field, its run directory: ``summary.json`` and ``results.md``
    (:mod:`jigless.bench.results`) are written there.
    """

    name: str
    help: str
    options: type[Any]
    run: Callable[[Any, Progress], dict[str, Any]]
    tables: Callable[[dict[str, Any], Any], Sequence[Any]]
    total: Callable[[Any], int | None] = lambda _opts: None
    headline: Callable[[dict[str, Any], Any], str] = lambda _s, _o: ""


def out_option(name: str) -> Any:
    """The run-directory option every bench that writes files takes."""
    return option(Path(f"runs/bench-{name}"), "Run directory.")


def names_option(text: str, known: Sequence[str], what: str) -> list[str]:
    """The comma-separated names of a bench option, each one of ``known``; a typed error naming them."""
    from jigless.errors import ConfigError

    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise ConfigError(f"unknown {what}(s) {', '.join(bad) or '(none)'}; known: {', '.join(known)}")
    return names


def pct(v: float | None) -> str:
    """A rate as a whole percentage ('-' for none)."""
    return "-" if v is None else f"{100 * v:.0f} %"


def measures_table(res: dict[str, Any], title: str, digits: int) -> Any:
    """A bench's scalar measures as a two-column table."""
    from rich.table import Table

    t = Table(title=title)
    t.add_column("measure")
    t.add_column("value", justify="right")
    for k, v in res.items():
        t.add_row(k, f"{v:.{digits}f}" if isinstance(v, float) else str(v))
    return t
