"""Where the gripper holds the second block at the start of an episode (seed 002 §3.4: "the position of the
grasp on the block is also randomized along the ridges of the block and along the block's up-axis").

A grasp is top-down (tool z along −world z) with the jaws closing along one of the block's grid axes that is
horizontal in the goal orientation. It is valid on a row of the block's top layer whose two end cells are
the block's extremes along the jaw axis in that row (the pads press on the two outer faces, and nothing
below the top layer sticks out under a pad) and whose width fits the jaws' stroke. The grasp point is drawn
on a valid row, shifted along the row's cross axis (the ridge) and up and down, within limits that keep the
pads on the row's faces.

Given the first block (``obstacles``: its cells in the goal-aligned frame, :func:`first_block_cells`), a row
is valid only if the jaws can place the block there and let go: the space the two fingers fill at the goal
over every jitter, widened outwards by :data:`RELEASE_OPEN_M` (the jaws opening) and by
:data:`JAW_MARGIN_M`, holds no cell of the first block. (Without the check, rows whose pads reach down beside
the first block's top cells were drawn: the fingers swept the first block away on a third of the servo's
failed development placements.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError
from jigless.pose import Pose, mat_to_quat
from jigless.samples.blocks import Block, Placement
from jigless.sim.grippers.robotiq_2f85 import ROBOTIQ_2F85

STROKE_MARGIN_M = 0.006
"""The jaws open at least this much wider than the row they close on [m]."""
RIDGE_JITTER = 0.25
"""Shift of the grasp along the ridge, a fraction of a cell [-] either way."""
UP_JITTER_M = (-0.004, 0.0055)
"""Shift of the TCP along the up-axis from the top layer's cell centres [m] (down, up)."""


RELEASE_OPEN_M = 0.010
"""How far each pad must be free to move outwards from the face it holds, to let go [m]."""
JAW_MARGIN_M = 0.002
"""Clearance kept between the fingers and the first block's cells [m]."""


@dataclass(frozen=True)
class GraspRow:
    """A row of the top layer the jaws can close on, in the goal-aligned grid (block 2's cells rotated by
    the placement's rotation; x, y horizontal, z up).

    Attributes:
        axis: the jaw axis, 0 (x) or 1 (y).
        centre: the row's centre [m] (goal-aligned block frame), TCP height at the top layer's cell centres.
        width_m: the distance between the two outer faces the pads press on [m].
        up_min_m: the lowest shift of the TCP along the up-axis [m] (:data:`UP_JITTER_M`'s, or higher where
            the first block's cells lie under the pads).
    """

    axis: int
    centre: tuple[float, float, float]
    width_m: float
    up_min_m: float = UP_JITTER_M[0]


def first_block_cells(first: Block, second: Block, placement: Placement) -> NDArray[np.float64]:
    """The first block's cell centres (n, 3) [m] in the second block's goal-aligned frame (the first
    block's axes, origin at the second block's centre resting in place): the ``obstacles`` of
    :func:`grasp_rows`."""
    return first.cell_centres() - placement.relative_pose(first, second).p


def _lowest_tcp(
    row: GraspRow, block: Block, obstacles: NDArray[np.float64], cell_half: float
) -> float | None:
    """The lowest up-axis shift of the TCP [m] (within :data:`UP_JITTER_M`) at which no obstacle cell (half
    size ``cell_half`` [m]) meets either finger's space at the goal; None when there is none: the pads'
    bottom must clear the top of every cell beside or below them."""
    pad = ROBOTIQ_2F85.pad_half
    axis, cross = row.axis, 1 - row.axis
    c = np.array(row.centre)
    lo = np.zeros((2, 2))
    hi = np.zeros((2, 2))
    for k, sign in enumerate((-1.0, 1.0)):
        face = c[axis] + sign * 0.5 * row.width_m
        outer = face + sign * (2.0 * pad[0] + RELEASE_OPEN_M)
        lo[k, 0], hi[k, 0] = min(face, outer), max(face, outer)
    reach = pad[1] + RIDGE_JITTER * block.unit_m
    lo[:, 1], hi[:, 1] = c[cross] - reach, c[cross] + reach
    gap = cell_half + JAW_MARGIN_M
    o = obstacles[:, [axis, cross]][:, None, :]
    beside = np.all((o > lo[None] - gap) & (o < hi[None] + gap), axis=-1).any(axis=1)
    lowest = UP_JITTER_M[0]
    if beside.any():
        top = float(obstacles[beside, 2].max()) + cell_half
        lowest = max(lowest, top + JAW_MARGIN_M + pad[2] - c[2])
    return lowest if lowest <= UP_JITTER_M[1] else None


def grasp_rows(
    block: Block,
    rotation: NDArray[np.float64],
    stroke_m: float,
    obstacles: NDArray[np.float64] | None = None,
) -> list[GraspRow]:
    """The valid rows for block 2 in the goal orientation ``rotation`` (3, 3): block frame → goal-aligned
    frame (a signed permutation; the goal's yaw about z does not matter); with ``obstacles`` (the first
    block's cells, :func:`first_block_cells`), only rows whose fingers stay clear of them at the goal."""
    u = block.unit_m
    pts = block.cell_centres() @ np.asarray(rotation, dtype=float).T
    idx = np.rint(pts / (0.5 * u)).astype(np.int64)  # half-cell integer coordinates: exact comparisons
    top = idx[:, 2].max()
    rows: list[GraspRow] = []
    for axis in (0, 1):
        cross = 1 - axis
        for g in sorted(set(idx[idx[:, 2] == top, cross].tolist())):
            in_row = idx[:, cross] == g
            along_top = idx[in_row & (idx[:, 2] == top), axis]
            along_all = idx[in_row, axis]
            lo, hi = along_top.min(), along_top.max()
            if along_all.min() < lo or along_all.max() > hi:
                continue  # a lower cell sticks out under a pad
            width = (hi - lo) * 0.5 * u + u - block.clearance_m
            if width > stroke_m - STROKE_MARGIN_M:
                continue
            c = np.zeros(3)
            c[axis] = 0.25 * u * (lo + hi)
            c[cross] = 0.5 * u * g
            c[2] = 0.5 * u * top
            row = GraspRow(axis, (float(c[0]), float(c[1]), float(c[2])), float(width))
            if obstacles is not None:
                lowest = _lowest_tcp(row, block, obstacles, 0.5 * (u - block.clearance_m))
                if lowest is None:
                    continue
                row = GraspRow(row.axis, row.centre, row.width_m, lowest)
            rows.append(row)
    return rows


def draw_grasp(
    block: Block,
    rotation: NDArray[np.float64],
    stroke_m: float,
    rng: np.random.Generator,
    obstacles: NDArray[np.float64] | None = None,
) -> tuple[Pose, float]:
    """A grasp for block 2 at the goal orientation ``rotation``: the TCP pose in block 2's frame and the
    width between the jaws [m]; drawn uniformly over the valid rows (clear of ``obstacles``, as in
    :func:`grasp_rows`), then jittered along the ridge and the up-axis.

    Raises:
        ConfigError: the block has no row the jaws can hold in that orientation.
    """
    rows = grasp_rows(block, rotation, stroke_m, obstacles)
    if not rows:
        raise ConfigError(f"block {block.name!r}: no top-layer row fits the jaws in this orientation")
    row = rows[int(rng.integers(len(rows)))]
    c = np.array(row.centre)
    c[1 - row.axis] += rng.uniform(-RIDGE_JITTER, RIDGE_JITTER) * block.unit_m
    c[2] += rng.uniform(row.up_min_m, UP_JITTER_M[1])
    x = np.zeros(3)
    x[row.axis] = 1.0 if rng.random() < 0.5 else -1.0  # either way round
    z = np.array([0.0, 0.0, -1.0])
    tool = np.column_stack([x, np.cross(z, x), z])  # tool axes in the goal-aligned frame
    r = np.asarray(rotation, dtype=float)
    return Pose.from_arrays(r.T @ c, mat_to_quat(r.T @ tool)), row.width_m


__all__ = ["GraspRow", "draw_grasp", "first_block_cells", "grasp_rows"]
