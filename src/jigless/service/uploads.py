"""STEP uploads a structure can refer to (``{"kind": "step", "upload": …, "solid": k, "frame": …}``).

``POST /v1/blocks/from-step`` keeps each file's blocks under the file's SHA-256 (its answer's ``upload``)
in a bounded, thread-safe store in the service's memory (:class:`Uploads`: the :data:`MAX_UPLOADS` latest
files; an older one is forgotten, as are all at a restart — send the file again). :func:`resolve` swaps
every reference of a structure for the upload's mesh block — its vertices scaled from the upload's units to
the structure's, the reference's frame and (if given) density — and validates the result as any structure
(sizes, bounds). An unknown upload or solid is one :class:`UploadError` line (422).
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from typing import Any

from jigless.errors import ConfigError
from jigless.service.schemas import UNIT_M, StepRefBlock, StructureIn
from jigless.service.step_upload import StepBlocks

MAX_UPLOADS = 32
"""Uploads kept (the latest; each at most the body limit's worth of mesh)."""


class UploadError(ConfigError):
    """A structure refers to an upload or a solid this service does not have (422)."""


def upload_id(data: bytes) -> str:
    """The id of an uploaded file: its SHA-256, hexadecimal."""
    return hashlib.sha256(data).hexdigest()


class Uploads:
    """The latest :data:`MAX_UPLOADS` uploads' blocks, by id (least recently used forgotten first)."""

    def __init__(self, capacity: int = MAX_UPLOADS) -> None:
        if capacity < 1:
            raise ConfigError(f"the upload store needs a capacity of at least 1, got {capacity}")
        self.capacity = capacity
        self._items: OrderedDict[str, StepBlocks] = OrderedDict()
        self._lock = threading.Lock()

    def put(self, key: str, blocks: StepBlocks) -> None:
        with self._lock:
            self._items[key] = blocks
            self._items.move_to_end(key)
            while len(self._items) > self.capacity:
                self._items.popitem(last=False)

    def get(self, key: str) -> StepBlocks | None:
        with self._lock:
            found = self._items.get(key)
            if found is not None:
                self._items.move_to_end(key)
            return found

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)


def _swap(i: int, ref: StepRefBlock, uploads: Uploads, units: str) -> dict[str, Any]:
    up = uploads.get(ref.upload)
    if up is None:
        raise UploadError(
            f"block {i} refers to upload {ref.upload[:12]}…, which this service does not hold (it keeps the "
            f"{uploads.capacity} latest; upload the file again)"
        )
    solids = up.structure.blocks
    if ref.solid >= len(solids):
        raise UploadError(f"block {i} refers to solid {ref.solid} of an upload with {len(solids)} solids")
    mesh_block = solids[ref.solid].model_dump(mode="json", by_alias=True, exclude_none=True)
    k = UNIT_M[up.structure.units] / UNIT_M[units]
    for v in mesh_block["mesh"]["vertex"].values():
        for axis in ("x", "y", "z"):
            v[axis] *= k
    mesh_block["frame"] = ref.frame.model_dump(mode="json")
    if ref.density_kg_m3 is not None:
        mesh_block["density_kg_m3"] = ref.density_kg_m3
    return mesh_block


def resolve(structure: StructureIn, uploads: Uploads) -> StructureIn:
    """``structure`` with every upload reference swapped for its mesh block (see the module); the same
    object when it has none.

    Raises:
        UploadError: an unknown upload or solid, or the swapped structure is invalid (its first problem).
    """
    if not any(isinstance(b, StepRefBlock) for b in structure.blocks):
        return structure
    blocks = [
        _swap(i, b, uploads, structure.units)
        if isinstance(b, StepRefBlock)
        else b.model_dump(mode="json", by_alias=True, exclude_none=True)
        for i, b in enumerate(structure.blocks)
    ]
    from pydantic import ValidationError

    try:
        return StructureIn.model_validate({"units": structure.units, "blocks": blocks})
    except ValidationError as e:
        first = e.errors()[0]
        msg = str(first.get("msg", "invalid")).removeprefix("Value error, ")
        raise UploadError(f"the structure with its uploads swapped in: {msg}") from None


__all__ = ["MAX_UPLOADS", "UploadError", "Uploads", "resolve", "upload_id"]
