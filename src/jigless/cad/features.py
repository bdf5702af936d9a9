"""Cylindrical and conical features of a solid, from its B-rep faces (OCP).

OpenCASCADE often splits a full cylinder into two half-faces; faces that share axis, radius, extent and
side are merged, and only features that go all the way round (angular span >= 2π·FULL_TURN_FRACTION)
are kept, so fillets and partial arcs do not pose as holes or shafts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepGProp import BRepGProp_Face
from OCP.BRepTools import BRepTools
from OCP.GeomAbs import GeomAbs_Cone, GeomAbs_Cylinder
from OCP.gp import gp_Pnt, gp_Vec
from OCP.TopAbs import TopAbs_FACE
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Shape

from jigless.cad.product import ConeFeature, CylinderFeature

FULL_TURN_FRACTION = 0.98
"""A feature must cover this fraction of a full turn to count (merged faces summed)."""

_TOL = 1e-6  # [model units] for matching axes, radii and extents when merging faces


@dataclass
class _Raw:
    kind: str
    axis: np.ndarray
    point: np.ndarray
    r0: float
    r1: float
    t0: float
    t1: float
    inward: bool
    span: float


def _up(axis: np.ndarray) -> np.ndarray:
    """Orient an axis to point up (or along +x / +y for horizontal axes), so equal axes compare equal."""
    for k in (2, 0, 1):
        if abs(axis[k]) > 1e-9:
            return axis if axis[k] > 0 else -axis
    return axis


def _face_raw(face: TopoDS_Shape) -> _Raw | None:
    f = TopoDS.Face_s(face)
    surf = BRepAdaptor_Surface(f)
    kind = surf.GetType()
    if kind not in (GeomAbs_Cylinder, GeomAbs_Cone):
        return None
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(f)
    span = umax - umin
    if kind == GeomAbs_Cylinder:
        geo = surf.Cylinder()
        ax = geo.Axis()
        r0 = r1 = geo.Radius()
        loc = ax.Location()
        d = ax.Direction()
        direction = np.array([d.X(), d.Y(), d.Z()])
        base = np.array([loc.X(), loc.Y(), loc.Z()])
        t0, t1 = vmin, vmax
    else:
        cone = surf.Cone()
        ax = cone.Axis()
        loc = ax.Location()
        d = ax.Direction()
        direction = np.array([d.X(), d.Y(), d.Z()])
        base = np.array([loc.X(), loc.Y(), loc.Z()])
        sa = cone.SemiAngle()
        # v runs along the generatrix: axial offset v·cos(a), radius R + v·sin(a)
        t0, t1 = vmin * math.cos(sa), vmax * math.cos(sa)
        r0 = cone.RefRadius() + vmin * math.sin(sa)
        r1 = cone.RefRadius() + vmax * math.sin(sa)
    # Side: compare the outward normal of the solid at a mid point with the radial direction.
    props = BRepGProp_Face(f)
    pnt, nrm = gp_Pnt(), gp_Vec()
    props.Normal(0.5 * (umin + umax), 0.5 * (vmin + vmax), pnt, nrm)
    p = np.array([pnt.X(), pnt.Y(), pnt.Z()])
    radial = (p - base) - np.dot(p - base, direction) * direction
    inward = float(np.dot(radial, [nrm.X(), nrm.Y(), nrm.Z()])) < 0.0
    up = _up(direction)
    if np.dot(up, direction) < 0:  # flip the parametrisation with the axis
        t0, t1, r0, r1 = -t1, -t0, r1, r0
    # Re-anchor the axis point at its closest point to the world origin, for merging.
    anchor = base - np.dot(base, up) * up
    shift = float(np.dot(base - anchor, up))
    return _Raw(
        "cyl" if kind == GeomAbs_Cylinder else "cone",
        up,
        anchor,
        r0,
        r1,
        t0 + shift,
        t1 + shift,
        inward,
        span,
    )


def _same(a: _Raw, b: _Raw) -> bool:
    return (
        a.kind == b.kind
        and a.inward == b.inward
        and np.allclose(a.axis, b.axis, atol=1e-9)
        and np.allclose(a.point, b.point, atol=_TOL * 10)
        and abs(a.r0 - b.r0) < _TOL
        and abs(a.r1 - b.r1) < _TOL
        and abs(a.t0 - b.t0) < _TOL * 10
        and abs(a.t1 - b.t1) < _TOL * 10
    )


def extract_features(
    shape: TopoDS_Shape, scale: float
) -> tuple[tuple[CylinderFeature, ...], tuple[ConeFeature, ...]]:
    """Full cylinders and cones of ``shape`` (already in world placement), lengths multiplied by ``scale``."""
    merged: list[_Raw] = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        raw = _face_raw(exp.Current())
        exp.Next()
        if raw is None:
            continue
        for m in merged:
            if _same(m, raw):
                m.span += raw.span
                break
        else:
            merged.append(raw)
    cyls: list[CylinderFeature] = []
    cones: list[ConeFeature] = []
    for m in merged:
        if m.span < 2 * math.pi * FULL_TURN_FRACTION:
            continue
        origin = (m.point + m.t0 * m.axis) * scale
        length = (m.t1 - m.t0) * scale
        axis = (float(m.axis[0]), float(m.axis[1]), float(m.axis[2]))
        org = (float(origin[0]), float(origin[1]), float(origin[2]))
        if m.kind == "cyl":
            cyls.append(CylinderFeature(m.r0 * scale, axis, org, length, m.inward))
        else:
            cones.append(ConeFeature(m.r0 * scale, m.r1 * scale, axis, org, length, m.inward))
    cyls.sort(key=lambda c: (c.origin[2], c.radius))
    cones.sort(key=lambda c: (c.origin[2], c.radius0))
    return tuple(cyls), tuple(cones)
