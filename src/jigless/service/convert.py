"""Between the wire (COMPAS data in the structure's units) and the simulator (SI, :mod:`jigless.sim.settle`).

The design frame is the structure's own: z up, the table top at z = 0. The robot cell sees it with its
origin at the block placer's assembly area centre, :data:`DESIGN_ORIGIN_M` (``BlockPlaceConfig.area_centre``,
0.45 m in front of the UR5e's base), so that a plan's reach check and a build's episodes put the blocks
where the robot of ``jigless/BlockPlace-v0`` works.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_place import BlockPlaceConfig
from jigless.errors import ConfigError
from jigless.pose import Pose, mat_to_quat
from jigless.sim.settle import BoxShape, HullShape, LibraryShape, SimBlock

if TYPE_CHECKING:
    from jigless.service.schemas import FrameData, StructureIn

DESIGN_ORIGIN_M: tuple[float, float, float] = (*BlockPlaceConfig().area_centre, 0.0)
"""Where the design origin lies in the robot cell's world frame [m]."""


def unit_m(units: str) -> float:
    """Metres per unit of ``units`` ("mm" or "m")."""
    from jigless.service.schemas import UNIT_M

    return UNIT_M[units]


def frame_rotation(f: FrameData) -> NDArray[np.float64]:
    """The frame's rotation matrix (3, 3): columns x, y (made orthogonal to x, as COMPAS does), z = x × y."""
    x = np.asarray(f.xaxis, dtype=float)
    x = x / np.abs(x).max()  # (scaled first: the norm of a vector near 1e308 would overflow)
    x = x / np.linalg.norm(x)
    y = np.asarray(f.yaxis, dtype=float)
    y = y / np.abs(y).max()
    y = y - (y @ x) * x
    y = y / np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def frame_to_pose(f: FrameData, scale_m: float) -> Pose:
    """The pose [m] of a COMPAS frame whose point is in units of ``scale_m`` metres."""
    return Pose.from_arrays(np.asarray(f.point, dtype=float) * scale_m, mat_to_quat(frame_rotation(f)))


def pose_to_frame(p: Pose, scale_m: float) -> dict[str, list[float]]:
    """COMPAS ``Frame.__data__`` of a pose [m], its point in units of ``scale_m`` metres (so that
    ``compas.geometry.Frame.__from_data__(d)`` rebuilds it)."""
    r = p.rotation
    return {
        "point": [float(v) / scale_m for v in p.position],
        "xaxis": [float(v) for v in r[:, 0]],
        "yaxis": [float(v) for v in r[:, 1]],
    }


def to_sim_blocks(s: StructureIn) -> list[SimBlock]:
    """The structure's blocks in SI units, in their order.

    Raises:
        ConfigError: a library block's clearance is not below its cell size, or a block still refers to an
            upload (:func:`jigless.service.uploads.resolve` swaps them in first).
    """
    from jigless.service.schemas import BoxBlock, MeshBlock, StepRefBlock

    k = unit_m(s.units)
    out: list[SimBlock] = []
    for i, b in enumerate(s.blocks):
        if isinstance(b, BoxBlock):
            shape: BoxShape | HullShape | LibraryShape = BoxShape(
                (b.box.xsize * k, b.box.ysize * k, b.box.zsize * k)
            )
            pose = frame_to_pose(b.box.frame, k)
        elif isinstance(b, MeshBlock):
            verts = tuple((v.x * k, v.y * k, v.z * k) for v in b.mesh.vertex.values())
            shape, pose = HullShape(verts), frame_to_pose(b.frame, k)
        elif isinstance(b, StepRefBlock):
            raise ConfigError(f"block {i} refers to upload {b.upload[:12]}…, which was not resolved")
        else:
            clearance = None if b.clearance is None else b.clearance * k
            shape, pose = LibraryShape(b.name, clearance), frame_to_pose(b.frame, k)
            try:
                shape.block  # noqa: B018 (validates the clearance)
            except ConfigError as e:
                raise ConfigError(f"block {i}: {e}") from None
        out.append(SimBlock(shape, pose, b.density_kg_m3))
    return out


def check_bounds(s: StructureIn) -> None:
    """Validate the structure's geometry in metres: every point within ``MAX_COORD_M`` of the origin, every
    block's extent within [``MIN_SIZE_M``, ``MAX_SIZE_M``] on each axis, clearances valid.

    Raises:
        ValueError: the first violation, naming the block (pydantic turns it into a 422 line).
    """
    from jigless.service.schemas import MAX_COORD_M, MAX_SIZE_M, MIN_SIZE_M, StepRefBlock

    if any(isinstance(b, StepRefBlock) for b in s.blocks):
        return  # (checked once the uploads are swapped in: jigless.service.uploads.resolve)
    try:
        blocks = to_sim_blocks(s)
    except ConfigError as e:
        raise ValueError(str(e)) from None
    u = s.units
    for i, b in enumerate(blocks):
        local = b.shape.points()
        ext = local.max(axis=0) - local.min(axis=0)
        if ext.min() < MIN_SIZE_M or ext.max() > MAX_SIZE_M:
            raise ValueError(
                f"block {i}: extents {_fmt(ext, u)} {u}; each must lie in "
                f"{_fmt([MIN_SIZE_M], u)}..{_fmt([MAX_SIZE_M], u)} {u}"
            )
        pts = b.points_world()
        if not np.all(np.isfinite(pts)) or float(np.abs(pts).max()) > MAX_COORD_M:
            raise ValueError(f"block {i} reaches beyond ±{_fmt([MAX_COORD_M], u)} {u} of the design origin")


def _fmt(values: NDArray[np.float64] | list[float], units: str) -> str:
    k = unit_m(units)
    return " × ".join(f"{float(v) / k:.6g}" for v in values)


def yaw_of(p: Pose) -> float | None:
    """The yaw [rad] of an upright pose (its z axis within 1° of vertical), else None."""
    r = p.rotation
    if r[2, 2] < math.cos(math.radians(1.0)):
        return None
    return math.atan2(r[1, 0], r[0, 0])


__all__ = [
    "DESIGN_ORIGIN_M",
    "check_bounds",
    "frame_rotation",
    "frame_to_pose",
    "pose_to_frame",
    "to_sim_blocks",
    "unit_m",
    "yaw_of",
]
