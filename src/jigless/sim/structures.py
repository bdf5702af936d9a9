"""Seed 002's goal structures: two blocks, the second placed on the first so that their joints fit.

A :class:`Placement` puts block 2's cells on block 1's grid (a cube rotation and an integer offset);
:func:`placements` enumerates the joint-fitting ones (both are the pure geometry of
:mod:`jigless.samples.blocks`, re-exported here), :func:`is_stable` checks, statically and in MuJoCo, that
block 2 stays where it is put, and :func:`draw_structures` draws seeded goal sets (§3.4, Fig. 8: thousands
of random configurations of one module connected to another) that :func:`save_structures` writes as JSON.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError, StructureFileError
from jigless.pose import Pose, axis_angle_quat, quat_angle
from jigless.samples.blocks import BLOCKS, Block, Cell, Placement, placements
from jigless.samples.blocks import ROTATIONS as ROTATIONS  # (re-exported: the placement geometry)
from jigless.samples.blocks import block as get_block

PERTURB_ENV, PERTURB_SCALE = "JIGLESS_PERTURB", 1e-9
"""As :data:`jigless.sim.world.PERTURB_ENV`: set to k, the stability check's start poses move by ~1e-9 m."""


STABLE_MOVE_M = 5e-4
"""A placed block is stable if its centre moves less than this while it settles [m]."""
STABLE_TURN_DEG = 1.0
"""… and it turns less than this [deg]."""
SETTLE_S = 1.0
"""How long the stability check simulates [s]."""
STABLE_MARGIN_M = 1e-3
"""… and its centre of mass lies this far inside its support polygon [m] (:func:`support_margin_m`)."""
TIMESTEP_S = 0.002
"""The stability check's MuJoCo time step [s]."""
FRICTION = 0.6
"""Sliding friction coefficient of block on block and block on table."""
CONTACT_TIMECONST_S = 0.005
"""Contact stiffness (MuJoCo solref time constant) [s]: stiff, so that a resting block sinks only ~0.01 mm."""

TRAIN_SEED = 20_002
"""Seed of the training structures (10 000 in the paper)."""
TEST_SEED = 21_002
"""Seed of the test structures (1 000, never one of the training ones)."""
VAL_SEED = 22_002
"""Seed of the validation structures (the evaluations during training; none a training or test one)."""

SCHEMA, SCHEMA_VERSION = "jigless.structures", 1

SAME_XY_M = 1e-3
"""Two structures with the same placement are the same if block 1's centres are this close [m] …"""
SAME_YAW_RAD = math.radians(1.0)
"""… and its yaws this close [rad]."""


@lru_cache(maxsize=16)
def _model(a: Block, b: Block) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A table plane and blocks ``a`` and ``b`` as free bodies of boxes (posed by qpos)."""

    def body(name: str, blk: Block) -> str:
        def v(x: NDArray[np.float64]) -> str:
            return " ".join(f"{e:.12g}" for e in x)

        rho = f"{blk.density_kg_m3:.9g}"
        boxes = zip(*blk.boxes(), strict=True)
        geoms = "".join(f'<geom type="box" pos="{v(c)}" size="{v(h)}" density="{rho}"/>' for c, h in boxes)
        return f'<body name="{name}"><freejoint/>{geoms}</body>'

    xml = f"""<mujoco model="structure"><option timestep="{TIMESTEP_S}"/>
  <default><geom friction="{FRICTION} 0.005 0.0001" solref="{CONTACT_TIMECONST_S} 1" condim="3"/></default>
  <worldbody><geom name="table" type="plane" size="0 0 1"/>{body("a", a)}{body("b", b)}</worldbody>
</mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def goal_in_table_frame(a: Block, b: Block, p: Placement) -> tuple[Pose, Pose]:
    """World poses of blocks 1 and 2 of a structure with block 1 at the origin of a table at z = 0 [m]."""
    pa = Pose((0.0, 0.0, float(a.half_extents[2])))
    return pa, pa @ p.relative_pose(a, b)


def hull_margin(points: NDArray[np.float64], x: NDArray[np.float64]) -> float:
    """Signed distance [m] of the 2-D point ``x`` from the convex hull of the 2-D ``points`` (positive
    inside). A hull without interior (a point or a segment) has only its outside: minus the distance."""
    from scipy.spatial import ConvexHull, QhullError

    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) >= 3:
        try:
            hull = ConvexHull(p)
            return float(np.min(-(hull.equations[:, :2] @ x + hull.equations[:, 2])))
        except QhullError:
            pass  # collinear: a segment
    a, b = p.min(axis=0), p.max(axis=0)
    if len(p) > 1:  # the segment through the collinear points: its two extremes along its direction
        u = p[np.argmax(np.linalg.norm(p - p[0], axis=1))] - p[0]
        t = (p - p[0]) @ u
        a, b = p[int(np.argmin(t))], p[int(np.argmax(t))]
    ab = b - a
    s = 0.0 if not np.any(ab) else float(np.clip((x - a) @ ab / (ab @ ab), 0.0, 1.0))
    return -float(np.linalg.norm(x - (a + s * ab)))


def _footprint(cells: Iterable[Cell], blk: Block) -> NDArray[np.float64]:
    """Corners (4n, 2) of the cells' bottom faces inset by clearance/2, in ``blk``'s frame [m]."""
    e = blk.clearance_m / 2.0 / blk.unit_m
    pts = [
        ((i + dx, j + dy) - blk.centre_cells[:2]) * blk.unit_m
        for i, j, _ in cells
        for dx in (e, 1.0 - e)
        for dy in (e, 1.0 - e)
    ]
    return np.array(pts, dtype=float)


def support_margin_m(a: Block, b: Block, p: Placement) -> float:
    """How far [m] the centres of mass lie inside their support polygons (negative: outside), statically.

    Block 2's support is the convex hull of its resting contact faces: its cells in block 1's lowest layer
    (standing on the table) or else its cells directly above a cell of block 1; where block 2 rests on
    block 1, the two blocks' common centre of mass must also lie over block 1's table footprint. The
    smaller margin is returned, both taken horizontally in block 1's frame.
    """
    k0 = int(a.cell_min[2])
    cells = p.cells(b)
    rel = p.relative_pose(a, b)
    com_b = rel.apply(b.centre_of_mass)
    occ = set(a.cells)
    on_table = [c for c in cells if c[2] == k0]
    if on_table:
        return hull_margin(_footprint(on_table, a), com_b[:2])
    resting = [c for c in cells if (c[0], c[1], c[2] - 1) in occ]
    if not resting:
        return -math.inf
    margin_b = hull_margin(_footprint(resting, a), com_b[:2])
    both = (a.mass_kg * a.centre_of_mass + b.mass_kg * com_b) / (a.mass_kg + b.mass_kg)
    base = [c for c in a.cells if c[2] == k0]
    return min(margin_b, hull_margin(_footprint(base, a), both[:2]))


def is_stable(a: Block, b: Block, p: Placement, *, settle_s: float = SETTLE_S) -> bool:
    """Whether block ``b`` placed on block ``a`` at ``p`` stays there.

    Two tests, both needed: statically, the centres of mass lie at least :data:`STABLE_MARGIN_M` inside
    their support polygons (:func:`support_margin_m`; a placement balanced on an edge settles or tips on
    the last bit of the floating-point path, and a goal should not depend on that); dynamically,
    :func:`settles`. Results are cached per (blocks with their clearances, placement, time).
    """
    return support_margin_m(a, b, p) >= STABLE_MARGIN_M and settles(a, b, p, settle_s=settle_s)


def settles(a: Block, b: Block, p: Placement, *, settle_s: float = SETTLE_S) -> bool:
    """The MuJoCo half of :func:`is_stable`.

    Simulates a table with ``a`` resting on it and ``b`` released at its resting goal pose, both free
    bodies of boxes (:meth:`Block.boxes`), for ``settle_s`` [s]; true iff ``b``'s centre moved less than
    :data:`STABLE_MOVE_M` and turned less than :data:`STABLE_TURN_DEG`, and ``a`` moved less than
    :data:`STABLE_MOVE_M`. Cached.
    """
    return _settles(a, b, p, float(settle_s))


def perturb_positions(qpos: NDArray[np.float64], index: Sequence[int], key: Iterable[int]) -> None:
    """Under ``$JIGLESS_PERTURB`` = k (:data:`PERTURB_ENV`), add N(0, :data:`PERTURB_SCALE`) to
    ``qpos[index]``, drawn from the seed (k, *key); otherwise do nothing (DESIGN.md principle 8: a result
    of one floating-point path fails under some k). For the block-placing models, which are not a
    :class:`jigless.sim.world.World`; the caller runs the forward pass."""
    k = os.environ.get(PERTURB_ENV, "")
    if not k:
        return
    rng = np.random.default_rng([int(k), *(int(x) for x in key)])
    idx = np.asarray(index, dtype=np.int64)
    qpos[idx] += rng.normal(0.0, PERTURB_SCALE, len(idx))


@lru_cache(maxsize=4096)
def _settles(a: Block, b: Block, p: Placement, settle_s: float) -> bool:
    m, d = _model(a, b)
    pa, pb = goal_in_table_frame(a, b, p)
    mujoco.mj_resetData(m, d)
    d.qpos[0:3], d.qpos[3:7] = pa.position, pa.quat
    d.qpos[7:10], d.qpos[10:14] = pb.position, pb.quat
    perturb_positions(d.qpos, [0, 1, 2, 7, 8, 9], [*p.matrix.ravel() + 1, *np.array(p.offset_cells) + 1000])
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=max(1, round(settle_s / m.opt.timestep)))
    if not np.all(np.isfinite(d.qpos)):
        return False
    moved_a = float(np.linalg.norm(d.qpos[0:3] - pa.p))
    moved_b = float(np.linalg.norm(d.qpos[7:10] - pb.p))
    turned_b = math.degrees(quat_angle(d.qpos[10:14], pb.q))
    return moved_a < STABLE_MOVE_M and moved_b < STABLE_MOVE_M and turned_b < STABLE_TURN_DEG


def stable_placements(a: Block, b: Block | None = None) -> list[Placement]:
    """The placements of ``b`` (default: a copy of ``a``) on ``a`` that :func:`is_stable` accepts."""
    other = a if b is None else b
    return [p for p in placements(a, other) if is_stable(a, other, p)]


@dataclass(frozen=True)
class Structure:
    """A two-block goal: block 1 lying on the table, block 2 placed on it.

    Attributes:
        block: registry name of both blocks (:data:`jigless.samples.blocks.BLOCKS`).
        clearance_m: their total joint clearance [m].
        placement: block 2 on block 1.
        first_xy_m: block 1's centre relative to the spawn area's centre [m].
        first_yaw_rad: block 1's yaw about the vertical [rad].
    """

    block: str
    clearance_m: float
    placement: Placement
    first_xy_m: tuple[float, float]
    first_yaw_rad: float

    @property
    def block_model(self) -> Block:
        """The block (both blocks are alike)."""
        return get_block(self.block, self.clearance_m)

    def first_pose(self, area_centre: Sequence[float] = (0.0, 0.0), table_z: float = 0.0) -> Pose:
        """World pose of block 1 resting on a table at height ``table_z``, around ``area_centre`` (x, y)
        [m]: its centre at its bounding box's half height above the table, yawed about z."""
        b = self.block_model
        x = float(area_centre[0]) + self.first_xy_m[0]
        y = float(area_centre[1]) + self.first_xy_m[1]
        q = axis_angle_quat((0.0, 0.0, 1.0), self.first_yaw_rad)
        return Pose.from_arrays((x, y, table_z + float(b.half_extents[2])), q)

    def second_goal(self, area_centre: Sequence[float] = (0.0, 0.0), table_z: float = 0.0) -> Pose:
        """World goal pose of block 2 (resting where the placement puts it) [m]."""
        b = self.block_model
        return self.first_pose(area_centre, table_z) @ self.placement.relative_pose(b, b)

    def same_as(self, other: Structure) -> bool:
        """Same block, placement, block 1 within :data:`SAME_XY_M` and :data:`SAME_YAW_RAD`."""
        return (
            self.block == other.block
            and self.placement == other.placement
            and math.dist(self.first_xy_m, other.first_xy_m) < SAME_XY_M
            and abs(_wrap(self.first_yaw_rad - other.first_yaw_rad)) < SAME_YAW_RAD
        )


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def draw_structures(
    n: int,
    seed: int,
    *,
    block: str = "sl",
    clearance_m: float | None = None,
    area_m: float = 0.6,
    exclude: Iterable[Structure] = (),
    keep: Callable[[Placement], bool] | None = None,
) -> list[Structure]:
    """``n`` seeded goal structures of two ``block`` blocks.

    Each is a stable placement (uniform over :func:`stable_placements`, or over those for which ``keep`` is
    true — e.g. the ones a gripper can hold in the goal orientation), block 1's centre uniform in the
    ``area_m`` square [m] around the area's centre and its yaw uniform in [−π, π); none is the same
    (:meth:`Structure.same_as`) as one in ``exclude`` or one drawn before.

    Raises:
        UnknownNameError: ``block`` is not registered.
        ConfigError: ``n`` is negative, ``area_m`` not positive, the clearance invalid, or the block has no
            stable placement.
    """
    if n < 0:
        raise ConfigError(f"the number of structures must be non-negative, got {n}")
    if not area_m > 0:
        raise ConfigError(f"the area must be positive, got {area_m} m")
    b = get_block(block, clearance_m)
    stable = [p for p in stable_placements(b) if keep is None or keep(p)]
    if not stable:
        raise ConfigError(f"block {block!r} has no stable placement on itself (that is kept)")
    taken: dict[Placement, list[tuple[float, float, float]]] = {}
    for s in exclude:
        if s.block == block:
            taken.setdefault(s.placement, []).append((*s.first_xy_m, s.first_yaw_rad))
    rng = np.random.default_rng(seed)
    out: list[Structure] = []
    while len(out) < n:
        p = stable[int(rng.integers(len(stable)))]
        x, y = (float(v) for v in rng.uniform(-area_m / 2.0, area_m / 2.0, size=2))
        yaw = float(rng.uniform(-math.pi, math.pi))
        prior = taken.setdefault(p, [])
        if any(
            math.hypot(x - u, y - w) < SAME_XY_M and abs(_wrap(yaw - t)) < SAME_YAW_RAD for u, w, t in prior
        ):
            continue
        prior.append((x, y, yaw))
        out.append(Structure(block, b.clearance_m, p, (x, y), yaw))
    return out


def train_test(
    n_train: int = 10_000,
    n_test: int = 1_000,
    *,
    block: str = "sl",
    clearance_m: float | None = None,
    area_m: float = 0.6,
    train_seed: int = TRAIN_SEED,
    test_seed: int = TEST_SEED,
    keep: Callable[[Placement], bool] | None = None,
) -> tuple[list[Structure], list[Structure]]:
    """The training and test sets: drawn from ``train_seed`` and ``test_seed``, the test set excluding
    every training structure (so they are disjoint); ``keep`` as in :func:`draw_structures`."""
    kw: dict[str, Any] = {"block": block, "clearance_m": clearance_m, "area_m": area_m, "keep": keep}
    train = draw_structures(n_train, train_seed, **kw)
    test = draw_structures(n_test, test_seed, exclude=train, **kw)
    return train, test


# ---- files ---------------------------------------------------------------------------------------------
def save_structures(
    path: str | Path, structures: Sequence[Structure], *, meta: Mapping[str, Any] | None = None
) -> Path:
    """Write ``structures`` (of one block and clearance) as schema-versioned JSON; ``meta`` (e.g. the seed)
    is stored with the block, clearance [m] and count. Returns the path."""
    kinds = {(s.block, s.clearance_m) for s in structures}
    if len(kinds) > 1:
        raise ConfigError(f"one file holds structures of one block and clearance, got {sorted(kinds)}")
    info: dict[str, Any] = {**(meta or {}), "n": len(structures)}
    if kinds:
        info["block"], info["clearance_m"] = next(iter(kinds))
    items = [
        {**s.placement.to_json(), "first_xy_m": list(s.first_xy_m), "first_yaw_rad": s.first_yaw_rad}
        for s in structures
    ]
    record = {"schema": SCHEMA, "version": SCHEMA_VERSION, "meta": info, "structures": items}
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    tmp.replace(out)  # atomic: an interrupted write never leaves half a file
    return out


def read_structures(path: str | Path) -> tuple[list[Structure], dict[str, Any]]:
    """The structures and the meta data of a file written by :func:`save_structures`.

    Raises:
        StructureFileError: the file is missing, not JSON, of another schema or version, or holds an
            invalid structure (unknown block, bad clearance, not a joint-fitting placement, a non-finite
            or missing number).
    """
    p = Path(path)
    try:
        record = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise StructureFileError(f"{p}: not a readable structure file ({e})") from None
    if not isinstance(record, dict) or record.get("schema") != SCHEMA:
        raise StructureFileError(f"{p}: not a structure file (schema is not {SCHEMA!r})")
    if record.get("version") != SCHEMA_VERSION:
        raise StructureFileError(
            f"{p}: version {record.get('version')!r}, this jigless reads {SCHEMA_VERSION}"
        )
    meta, items = record.get("meta"), record.get("structures")
    if not isinstance(meta, dict) or not isinstance(items, list) or meta.get("n") != len(items):
        raise StructureFileError(f"{p}: needs 'meta' with 'n' and a list of that many 'structures'")
    if not items:
        return [], meta
    if meta.get("block") not in BLOCKS:
        raise StructureFileError(
            f"{p}: unknown block {meta.get('block')!r}; valid: {', '.join(sorted(BLOCKS))}"
        )
    try:
        b = get_block(meta["block"], float(meta["clearance_m"]))
    except (KeyError, TypeError, ValueError, ConfigError) as e:
        raise StructureFileError(f"{p}: bad clearance in meta ({e})") from None
    valid = set(placements(b, b))
    out: list[Structure] = []
    for n, it in enumerate(items):
        try:
            rot = tuple(tuple(int(x) for x in row) for row in it["rotation"])
            off, xy = tuple(int(x) for x in it["offset_cells"]), tuple(float(x) for x in it["first_xy_m"])
            yaw = float(it["first_yaw_rad"])
            if len(off) != 3 or len(xy) != 2 or not all(math.isfinite(v) for v in (*xy, yaw)):
                raise ValueError("wrong lengths or non-finite numbers")
            pl = Placement(rot, off)  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError, ConfigError) as e:
            raise StructureFileError(f"{p}: structure {n} is malformed ({e})") from None
        if pl not in valid:
            raise StructureFileError(f"{p}: structure {n} is not a joint-fitting placement of {b.name!r}")
        out.append(Structure(b.name, b.clearance_m, pl, (xy[0], xy[1]), yaw))
    return out, meta


def load_structures(path: str | Path) -> list[Structure]:
    """The structures of a file written by :func:`save_structures` (see :func:`read_structures`)."""
    return read_structures(path)[0]
