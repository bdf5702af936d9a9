"""How a cell looks to a person (reports and replays): colours that tell robot, gripper and parts apart,
lighting that shows shape, the assembly area and the feeder slots marked.

Only what the renderer draws changes: geom colours (their alpha is kept), the lights' intensities and
markers added to the rendered scene (never to the model). Physics, the F/T sensor and the wrist camera's
depth images are untouched, so a dressed world simulates exactly as a plain one.
"""

from __future__ import annotations

import mujoco
import numpy as np

from jigless.sim.world import World

ARM_RGB = (0.62, 0.72, 0.82)
"""The arm's links: a light steel blue (a UR's colour)."""
JOINT_RGB = (0.22, 0.28, 0.36)
"""Every second link, so that the joints read."""
GRIPPER_RGB = (0.18, 0.18, 0.2)
PAD_RGB = (0.95, 0.75, 0.1)
"""The finger pads: yellow, where the part is held."""
TABLE_RGB = (0.86, 0.86, 0.84)
AREA_RGBA = (0.15, 0.65, 0.25, 0.55)
"""The assembly area's marker: a green disc."""
FEEDER_RGBA = (0.25, 0.3, 0.45, 0.45)
"""A feeder slot's marker: a slate-grey disc."""
MARKER_RADIUS_M = 0.03


def _subtree(m: mujoco.MjModel, root: int) -> set[int]:
    out = {root}
    for b in range(root + 1, m.nbody):
        if int(m.body_parentid[b]) in out:
            out.add(b)
    return out


def dress(world: World) -> None:
    """Give ``world``'s model readable colours and lighting (see the module's note: render-only)."""
    m = world.model
    base = m.body("robot_base").id
    arm = _subtree(m, base)
    grip_root = next((b for b in sorted(arm) if m.body(b).name == "gripper"), None)
    gripper = _subtree(m, grip_root) if grip_root is not None else set()
    depth = {b: 0 for b in arm}
    for b in sorted(arm):
        if b != base:
            depth[b] = depth[int(m.body_parentid[b])] + 1
    pads = set(int(g) for g in world.pad_geoms)
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        if g in pads:
            rgb = PAD_RGB
        elif b in gripper:
            rgb = GRIPPER_RGB
        elif b in arm:
            rgb = JOINT_RGB if depth[b] % 2 == 0 else ARM_RGB
        elif m.geom(g).name == "table":
            rgb = TABLE_RGB
        else:
            continue
        m.geom_rgba[g, :3] = rgb
        m.geom_matid[g] = -1
    m.vis.headlight.ambient[:] = 0.45
    m.vis.headlight.diffuse[:] = 0.5
    m.vis.headlight.specular[:] = 0.1
    m.light_diffuse[:] = 0.55
    m.light_ambient[:] = 0.05
    m.vis.rgba.haze[:] = (0.93, 0.95, 0.98, 1.0)


def add_markers(scene: mujoco.MjvScene, world: World, area_xy: tuple[float, float]) -> None:
    """Draw the assembly area (a green disc) and the feeder slots (grey discs) on the table of an updated
    ``scene``."""
    slots = tuple(world.names.feeder_slots)
    need = 1 + len(slots)
    if scene.ngeom + need > scene.maxgeom:
        return
    eye = np.eye(3).ravel()

    def disc(xy: tuple[float, float], radius: float, rgba: tuple[float, ...], z: float) -> None:
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            g,
            int(mujoco.mjtGeom.mjGEOM_CYLINDER),
            np.array([radius, 0.0004, 0.0]),  # a cylinder's (radius, half-height)
            np.array([xy[0], xy[1], z]),
            eye,
            np.asarray(rgba, dtype=np.float32),
        )
        scene.ngeom += 1

    disc(area_xy, MARKER_RADIUS_M * 1.6, AREA_RGBA, 0.0006)
    for xy in slots:
        disc(xy, MARKER_RADIUS_M, FEEDER_RGBA, 0.0005)


def overview_camera(world: World, area_xy: tuple[float, float]) -> mujoco.MjvCamera:
    """A fixed camera that sees the robot, the feeders and the assembly area from the front left."""
    slots = np.asarray(world.names.feeder_slots or [area_xy], dtype=float)
    pts = np.vstack([slots, np.asarray(area_xy)[None, :], [[0.0, 0.0]]])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    span = float(np.max(pts.max(axis=0) - pts.min(axis=0)))
    cam = mujoco.MjvCamera()
    cam.lookat[:] = (centre[0], centre[1], 0.12)
    cam.distance = max(1.0, 1.2 * span + 0.5)
    cam.azimuth, cam.elevation = 205.0, -48.0
    return cam
