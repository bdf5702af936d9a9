"""Localising a part from the wrist depth image: the centroid of the points on its top face.

The top face of a part is found as the points whose height lies within :data:`HEIGHT_BAND_M` of the height
the CAD gives for it, near where the part is expected. For the turned parts of stack products the top face is
symmetric about the part axis, so its centroid is the axis.
"""

from __future__ import annotations

import math

import numpy as np

from jigless.pose import Pose, tool_down
from jigless.sim.cell import Cell
from jigless.sim.heightmap import Heightmap, HeightmapView, heightmap
from jigless.sim.sensors import DepthImage

HEIGHT_BAND_M = 0.0012
"""Half width of the height band that selects a top face [m]."""
MIN_POINTS = 30
"""Fewest points for a localisation to count."""
SEARCH_STANDOFF_M = 0.25
"""Camera height above the expected top for the first, wide look [m]."""
REFINE_STANDOFF_M = 0.13
"""Camera height for the precise, centred look [m]."""


def top_centroid(
    image: DepthImage, top_z: float, near_xy: tuple[float, float], radius_m: float
) -> tuple[float, float, int] | None:
    """(x, y, n) of the centroid of the top face at height ``top_z`` within ``radius_m`` of ``near_xy``."""
    pts = image.points_world()
    dz = np.abs(pts[:, 2] - top_z)
    dxy = np.hypot(pts[:, 0] - near_xy[0], pts[:, 1] - near_xy[1])
    sel = (dz < HEIGHT_BAND_M) & (dxy < radius_m)
    n = int(np.count_nonzero(sel))
    if n < MIN_POINTS:
        return None
    c = pts[sel, :2].mean(axis=0)
    return float(c[0]), float(c[1]), n


def camera_over(cell: Cell, xy: tuple[float, float], height: float, yaw: float = 0.0) -> Pose:
    """The TCP pose (tool down, turned by ``yaw`` [rad]) that puts the wrist camera at ``height`` [m]
    straight above ``xy``."""
    cam = cell.camera_in_tool()
    tool = Pose.from_arrays((0, 0, 0), tool_down(yaw))
    off = tool.rotation @ cam.p  # camera position relative to the TCP, world axes
    return Pose.from_arrays((xy[0] - off[0], xy[1] - off[1], height - off[2]), tool.quat)


def look(cell: Cell, xy: tuple[float, float], view: HeightmapView, surface_z: float = 0.0) -> Heightmap:
    """The heightmap ``view`` of the square centred on ``xy``: the wrist camera ``view.standoff_m`` above
    ``surface_z`` [m] (the top of the part looked at; the table for the assembly area), reached by one
    collision-free joint move from wherever the tool is (a straight lift first failed over the farthest
    feeder slot, where the stretched arm cannot rise that high). A held part hangs out of the view."""
    return look_with_image(cell, xy, view, surface_z)[0]


def look_with_image(
    cell: Cell, xy: tuple[float, float], view: HeightmapView, surface_z: float = 0.0
) -> tuple[Heightmap, DepthImage]:
    """:func:`look`, with the depth image its heightmap was made of (for sub-pixel measurements)."""
    cell.move_to(camera_over(cell, xy, surface_z + view.standoff_m))
    image = cell.capture_depth()
    return heightmap(image, xy, view.crop_m, view.pixels), image


def locate(
    cell: Cell,
    top_z: float,
    near_xy: tuple[float, float],
    search_radius_m: float,
    face_radius_m: float,
    refine: int = 1,
    yaw: float = 0.0,
    standoff_m: float = SEARCH_STANDOFF_M,
) -> tuple[float, float] | None:
    """Reach over ``near_xy``, look within ``search_radius_m``, then ``refine`` times again centred over
    the estimate (keeping points within ``face_radius_m`` + 6 mm of it); the tool is turned by ``yaw``
    [rad], the first look is from ``standoff_m`` [m] above the top. Returns the top face's centre (x, y)
    [m], or None if nothing is at ``top_z`` there."""
    xy = near_xy
    radius = search_radius_m
    standoff = standoff_m
    found: tuple[float, float] | None = None
    for k in range(1 + refine):
        # the first move is the transfer there; a refining one is what the second look costs
        with cell.phase("look" if k else "transfer"):
            cell.move_to(camera_over(cell, xy, top_z + standoff, yaw))
        est = top_centroid(cell.capture_depth(), top_z, xy, radius)
        if est is None:
            return found
        found = (est[0], est[1])
        xy = found
        standoff = REFINE_STANDOFF_M
        radius = face_radius_m + 0.006
    return found


def distance(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])
