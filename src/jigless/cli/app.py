"""The `jigless` application: its Typer app, the consoles, and the one place where errors become one line.

Humans get tables and progress bars on the consoles; machines get files and ``--json`` on stdout.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from jigless.errors import JiglessError

# MuJoCo picks its OpenGL backend when it is first imported: headless EGL unless the user chose another
os.environ.setdefault("MUJOCO_GL", "egl")

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,  # help texts are plain: units in brackets ([m], [s]) stay
    help="Learning-based robotic assembly from STEP files.",
)
out = Console()
err = Console(stderr=True)


@app.callback()
def _main(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks and debug logs.")] = False,
    backend: Annotated[
        str | None,
        typer.Option(help="Where trials run: process (local processes) or ray [default: process]."),
    ] = None,
    address: Annotated[
        str | None, typer.Option(help="The Ray cluster to join (HOST:PORT or auto); default: a local Ray.")
    ] = None,
) -> None:
    import os

    from jigless.runs.campaign import ADDRESS_ENV, BACKEND_ENV, BACKENDS

    if backend is not None:
        if backend not in BACKENDS:
            raise typer.BadParameter(
                f"{backend!r} is not one of {', '.join(BACKENDS)}", param_hint="--backend"
            )
        os.environ[BACKEND_ENV] = backend
    if address is not None:
        os.environ[ADDRESS_ENV] = address
    logging.basicConfig(
        level=logging.DEBUG if debug else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )


def product_path(file: Path | None) -> str:
    """``file``, or the bundled default sample's STEP file."""
    from jigless.samples import DEFAULT_SAMPLE, sample_path

    return str(sample_path(DEFAULT_SAMPLE)) if file is None else str(file)


def bar(label: str, *fields: str) -> Progress:
    """A progress bar on stderr: label, bar, n/total, ``fields`` (each a ``{task.fields[...]}`` text)."""
    cols = [TextColumn(f) for f in fields]
    return Progress(
        TextColumn(label), BarColumn(), MofNCompleteColumn(), *cols, TimeElapsedColumn(), console=err
    )


@contextmanager
def lazy_bar(label: str, *fields: str) -> Iterator[Callable[..., None]]:
    """A progress bar (as :func:`bar`) that appears with its first update — ``update(total, completed,
    **fields)`` — so that bad input, found before any work starts, prints one error line and no bar."""
    progress = bar(label, *fields)
    task: list[TaskID] = []

    def update(total: int | None, completed: int, **kw: Any) -> None:
        if not task:
            progress.start()
            task.append(progress.add_task(label, total=total, **kw))
        progress.update(task[0], total=total, completed=completed, **kw)

    try:
        yield update
    finally:
        if task:  # (stopping a bar that never started still writes to the terminal)
            progress.stop()


def _fail(message: str) -> NoReturn:
    """One line on stderr (never wrapped), exit status 1."""
    sys.stderr.write("error: " + " ".join(message.split()) + "\n")
    sys.exit(1)


def _debug(argv: list[str]) -> bool:
    """Whether ``--debug`` was given to the application (before the command)."""
    for a in argv:
        if a == "--debug":
            return True
        if not a.startswith("-"):
            return False
    return False


def main(argv: list[str] | None = None) -> None:
    """Entry point: JiglessError and bad input become one line on stderr and exit status 1."""
    args = sys.argv[1:] if argv is None else argv
    debug = _debug(args)
    try:
        # standalone_mode=False makes typer *return* the status of an Exit (Ctrl-C: 130) instead of raising it
        code = app(args=args, standalone_mode=False)
    except (JiglessError, FileNotFoundError, PermissionError, IsADirectoryError) as e:
        if debug:
            raise
        _fail(str(e))
    except (typer.Exit, SystemExit) as e:
        code = getattr(e, "exit_code", getattr(e, "code", 0))
        sys.exit(code)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(130)
    except Exception as e:
        # command-line usage errors (typer's click exceptions carry format_message and exit_code)
        fmt = getattr(e, "format_message", None)
        if callable(fmt) and isinstance(getattr(e, "exit_code", None), int) and not debug:
            msg = " ".join(str(fmt()).split())
            if msg:  # (no arguments at all: the help was shown, nothing more to say)
                sys.stderr.write(f"error: {msg}\n")
            sys.exit(e.exit_code)  # type: ignore[attr-defined]
        if type(e).__name__ == "Abort":
            sys.stderr.write("aborted\n")
            sys.exit(130)
        raise
    if isinstance(code, int) and not isinstance(code, bool) and code != 0:
        if code == 130:
            sys.stderr.write("interrupted\n")
        sys.exit(code)
