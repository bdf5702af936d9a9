"""The `jigless` command line (typer + rich): it parses, calls and prints; the work is in the layers below.

``app`` holds the application and its error handling; ``assemble`` the product commands (analyze,
assemble, samples); ``report`` the reports and replays of run directories; ``train`` the trainers;
``bench`` the benchmarks, one command per :data:`jigless.bench.BENCHES` entry; ``serve`` the
design-tool bridge.
"""

from jigless.cli import assemble, bench, report, serve, train
from jigless.cli.app import app, main

__all__ = ["app", "assemble", "bench", "main", "report", "serve", "train"]
