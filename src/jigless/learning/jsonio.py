"""JSON files of the learned models (Fuzzy ARTMAP networks, recognisers, agents): written atomically, read
back with one clear error for a file that is missing, unreadable or not a JSON object."""

from __future__ import annotations

import json
import os
import typing
from collections.abc import Mapping
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any, TypeVar

from jigless.errors import ConfigError


def save_json(path: str | os.PathLike[str], record: dict[str, Any]) -> Path:
    """Write ``record`` as JSON at ``path`` atomically (``<path>.part``, then rename); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(path.name + ".part")
    part.write_text(json.dumps(record))
    part.replace(path)
    return path


def load_json(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    """The JSON object at ``path``; ConfigError naming ``what`` was expected when it cannot be read."""
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read {what}: {exc}") from None
    if not isinstance(d, dict):
        raise ConfigError(f"{path}: not {what}")
    return d


T = TypeVar("T")


def dataclass_from_dict(cls: type[T], d: Mapping[str, Any]) -> T:
    """``cls`` (a dataclass) from its ``asdict`` form: nested dataclass fields rebuilt, lists back to tuples;
    an unknown key is a ConfigError."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    if set(d) - names:
        raise ConfigError(f"unknown {cls.__name__} fields {sorted(set(d) - names)}")
    kw: dict[str, Any] = {}
    for k, v in d.items():
        t = hints[k]
        if isinstance(t, type) and is_dataclass(t) and isinstance(v, Mapping):
            kw[k] = dataclass_from_dict(t, v)
        else:
            kw[k] = tuple(v) if isinstance(v, list) else v
    return cls(**kw)
