"""Collision classes: which kinds of geometry touch which (MuJoCo contype/conaffinity bits).

Turned parts touch each other sideways through their bands (rings against shafts) and end-on through thin
end caps, so two stacked rings rest on a few cap contacts instead of hundreds of box–box contacts.
"""

from __future__ import annotations

from enum import IntFlag


class Bit(IntFlag):
    RING = 1
    """Bore rings of turned parts (boxes)."""
    SOLID = 2
    """Solid bands (cylinders, frustums) and convex hulls of other parts."""
    CAP = 4
    """End caps of turned parts: their axial faces."""
    LIP = 8
    """Flexible snap-fit lip segments."""
    TABLE = 16
    ARM = 32
    """Robot links, palm and finger bodies (not the pads)."""
    PAD = 64
    """Finger pads."""


AFFINITY: dict[Bit, Bit] = {
    Bit.RING: Bit.SOLID | Bit.PAD | Bit.ARM,
    Bit.SOLID: Bit.RING | Bit.SOLID | Bit.LIP | Bit.PAD | Bit.ARM | Bit.TABLE,
    Bit.CAP: Bit.CAP | Bit.TABLE,
    Bit.LIP: Bit.SOLID,
    Bit.TABLE: Bit.CAP | Bit.SOLID | Bit.ARM | Bit.PAD,
    Bit.ARM: Bit.TABLE | Bit.RING | Bit.SOLID,
    Bit.PAD: Bit.RING | Bit.SOLID | Bit.TABLE,
}


def geom_class(kind: Bit) -> dict[str, int]:
    """contype/conaffinity keyword arguments for a geom of class ``kind``."""
    return {"contype": int(kind), "conaffinity": int(AFFINITY[kind])}


def collides(a: Bit, b: Bit) -> bool:
    """Whether MuJoCo will test geoms of classes a and b for contact."""
    return bool((a & AFFINITY[b]) or (b & AFFINITY[a]))
