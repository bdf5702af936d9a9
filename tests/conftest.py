import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def sample_dir(tmp_path_factory):
    from jigless.samples import export_sample

    d = tmp_path_factory.mktemp("samples")
    for n in ("stack4-plastic", "stack4-metal"):
        export_sample(n, d / f"{n}.step")
    return d


@pytest.fixture(scope="session")
def plastic(sample_dir):
    from jigless.cad import analyze, read_step

    p = read_step(sample_dir / "stack4-plastic.step")
    return p, analyze(p)


def run_cli(*args, **kw):
    """``python -m jigless.cli ARGS`` in a subprocess, output captured as text (``kw``: env, cwd)."""
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "jigless.cli", *map(str, args)], capture_output=True, text=True, **kw
    )
