"""``jigless bench NAME``: one command per :data:`jigless.bench.BENCHES` entry, generated from its options.

The group loads a bench's module only when that bench is asked for (its imports — torch, the simulator —
cost seconds), and turns every field of the bench's options dataclass into a command-line option (or an
argument) with the field's help, type, default and lower bound. Every bench also takes ``--json``: the
summary as one JSON object on stdout instead of tables.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import sys
import time
import typing
from collections.abc import Callable
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from jigless.bench import BENCHES, Bench, bench
from jigless.bench.results import results_md
from jigless.cli.app import app, bar, out
from jigless.runs.campaign import write_json


def _parameters(b: Bench) -> list[inspect.Parameter]:
    hints = typing.get_type_hints(b.options)
    params = []
    for f in dataclasses.fields(b.options):
        m = f.metadata
        kw: dict[str, Any] = {"help": m.get("help", "")}
        if m.get("min") is not None:
            kw["min"] = m["min"]
        name = f.name.replace("_", "-")
        flag = f"--{name}/--no-{name}" if hints[f.name] is bool else f"--{name}"  # a bool can be turned off
        info = typer.Argument(**kw) if m.get("argument") else typer.Option(flag, **kw)
        params.append(
            inspect.Parameter(
                f.name,
                inspect.Parameter.KEYWORD_ONLY,
                default=f.default,
                annotation=Annotated[hints[f.name], info],
            )
        )
    as_json = typer.Option("--json", help="Print the summary as one JSON object instead of tables.")
    params.append(
        inspect.Parameter(
            "as_json", inspect.Parameter.KEYWORD_ONLY, default=False, annotation=Annotated[bool, as_json]
        )
    )
    films = typer.Option(
        "--replays/--no-replays",
        help="Film the first success and failures into report.html (where the bench's trials can be "
        "replayed; each film re-runs its trial).",
    )
    params.append(
        inspect.Parameter(
            "replays", inspect.Parameter.KEYWORD_ONLY, default=True, annotation=Annotated[bool, films]
        )
    )
    return params


def _command(b: Bench) -> Callable[..., None]:
    def run(**kw: Any) -> None:
        as_json = bool(kw.pop("as_json"))
        films = bool(kw.pop("replays"))
        opts = b.options(**kw)
        total = b.total(opts)
        t0 = time.perf_counter()
        if total is None:
            summary = b.run(opts, lambda _what: None)
        else:
            with bar(b.name) as progress:
                task = progress.add_task("work", total=total)
                summary = b.run(opts, lambda _what: progress.advance(task))
        wall = time.perf_counter() - t0
        items = b.tables(summary, opts)
        opts.out.mkdir(parents=True, exist_ok=True)
        write_json(opts.out / "summary.json", summary)
        text = results_md(b.name, _argv(b, opts), items, b.headline(summary, opts), wall)
        (opts.out / "results.md").write_text(text)
        from jigless.cli.report import write_report_with_bar

        write_report_with_bar(opts.out, films)
        if as_json:
            sys.stdout.write(json.dumps(summary, indent=2) + "\n")
            return
        for item in items:
            out.print(item, highlight=False)
        out.print(f"{wall:.0f} s; results in {opts.out}")

    run.__signature__ = inspect.Signature(_parameters(b))  # type: ignore[attr-defined]
    run.__doc__ = b.help
    return run


def _argv(b: Bench, opts: Any) -> list[str]:
    """The command line that runs ``b`` with ``opts`` (the options that differ from the defaults)."""
    args = ["bench", b.name]
    for f in dataclasses.fields(opts):
        v = getattr(opts, f.name)
        if v == f.default:
            continue
        flag = "--" + f.name.replace("_", "-")
        if isinstance(v, bool):
            args.append(flag if v else "--no-" + f.name.replace("_", "-"))
        elif f.metadata.get("argument"):
            args.append(str(v))
        else:
            args += [flag, str(v)]
    return args


class _BenchGroup(TyperGroup):
    """The benches, each loaded when asked for."""

    def list_commands(self, ctx: Any) -> list[str]:
        return sorted(BENCHES)

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name not in BENCHES:
            return None
        sub = typer.Typer(add_completion=False, rich_markup_mode=None)
        sub.command(cmd_name)(_command(bench(cmd_name)))
        return typer.main.get_command(sub)


bench_app = typer.Typer(
    cls=_BenchGroup,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Benchmarks that produce the project's figures.",
)
app.add_typer(bench_app, name="bench")
