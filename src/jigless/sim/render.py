"""Rendering pictures for people (reports): the product assembled at the assembly area."""

from __future__ import annotations

import io

import mujoco
import numpy as np

from jigless.cad.plan import AssemblyPlan
from jigless.cad.product import Product
from jigless.sim.config import CellConfig
from jigless.sim.staging import stage_assembled
from jigless.sim.world import World, build_world


def render_world(
    world: World,
    lookat: tuple[float, float, float],
    width: int = 640,
    height: int = 480,
    distance: float = 0.35,
    azimuth: float = 135.0,
    elevation: float = -30.0,
) -> bytes:
    """A PNG of the world seen from a free camera around ``lookat`` [m]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cam = mujoco.MjvCamera()
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    with mujoco.Renderer(world.model, height, width) as r:
        r.update_scene(world.data, camera=cam)
        img = r.render()
    buf = io.BytesIO()
    plt.imsave(buf, np.ascontiguousarray(img), format="png")
    return buf.getvalue()


def render_assembled(product: Product, plan: AssemblyPlan, cfg: CellConfig) -> bytes:
    """A PNG of the product in its CAD assembly at the assembly area (what a completed trial builds)."""
    world = build_world(product, plan, cfg)
    stage_assembled(world, product, plan, cfg.assembly_area)
    base = product.part(plan.base)
    top = max(p.bbox_max[2] for p in product.parts) - base.bbox_min[2]
    return render_world(world, (cfg.assembly_area[0], cfg.assembly_area[1], 0.5 * top))
