"""Where the skills' model files live: ``$JIGLESS_WEIGHTS`` (a directory) or the package's ``weights/``."""

from __future__ import annotations

import os
from pathlib import Path

from jigless.errors import ConfigError

PACKAGE_WEIGHTS = Path(__file__).resolve().parent.parent / "weights"
"""Shipped weights for the bundled sample products."""

MAKERS = {
    "grasp.pt": "train grasp",
    "place.pt": "train place",
    "stn.pt": "train stn",
    "ca_assembly.json": "train pkb",
    "td3_blockplace.zip": "train td3",
}
"""The command that makes each shipped file."""


def weights_file(name: str) -> Path:
    """``name`` in ``$JIGLESS_WEIGHTS`` or the shipped weights; a missing one is a ConfigError naming the
    command that makes it."""
    root = Path(os.environ.get("JIGLESS_WEIGHTS", PACKAGE_WEIGHTS))
    path = root / name
    if not path.exists():
        raise ConfigError(
            f"no {name} in {root}: run `jigless {MAKERS.get(name, 'train')}` and set JIGLESS_WEIGHTS to its "
            "directory"
        )
    return path
