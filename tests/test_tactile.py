"""The DIGIT-like tactile sensor (seed 002 §3.5): the taxel grid reads a pressed sphere where it is and as
deep as it is, the renderer's flat gel is exactly its reference and a press makes a blob that grows with
depth, and in the block cell a held block makes mirror-consistent images on both fingers that change when
the block is pushed in the grasp."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from jigless.envs.block_place import BlockPlaceConfig, BlockPlaceEnv, task_structures
from jigless.errors import ConfigError
from jigless.sim.block_cell import BlockCellConfig
from jigless.sim.tactile import TactileConfig, TactileReader, add_tactile, taxel_grid
from jigless.sim.tactile_render import DigitRenderer

DEV_SEED = 11
"""Structures for these tests (a development seed: never a bench's)."""
CFG = TactileConfig()
PAD_HALF = (0.004, 0.011, 0.018)
FINGER_X = 0.01
"""The test finger's body position along tool x [m] (its pad's inner face at FINGER_X - PAD_HALF[0])."""


def _press(depth_m: float, y: float = 0.003, z: float = -0.005, radius: float = 0.004) -> np.ndarray:
    """Taxel depths (rows, cols) [m] of one pad with a sphere of ``radius`` [m] pressed ``depth_m`` [m]
    into its inner face at tool (y, z) [m] (placed there, no dynamics)."""
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    finger = spec.worldbody.add_body(name="finger", pos=[FINGER_X, 0.0, 0.0])
    finger.add_geom(name="pad", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PAD_HALF))
    sensor = add_tactile(spec, "pad", "digit", CFG)
    face = FINGER_X - PAD_HALF[0]
    ball = spec.worldbody.add_body(name="ball", pos=[face - radius + depth_m, y, z])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0.0, 0.0])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    depth, slip = TactileReader(model, (sensor,), CFG).read(data)
    assert depth.shape == (1, CFG.rows, CFG.cols) and slip.shape == (1, CFG.rows, CFG.cols, 2)
    return depth[0]


def _diff(img: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Per-pixel |img - ref| summed over the channels (H, W)."""
    return np.abs(img.astype(float) - ref.astype(float)).sum(axis=-1)


# ---- the sensor and the renderer on a pressed sphere ---------------------------------------------------
def test_no_contact_gives_the_reference_image() -> None:
    depth = _press(-0.001)  # the sphere 1 mm off the face
    assert np.all(depth == 0.0)
    renderer = DigitRenderer(CFG)
    ref = renderer.reference()
    assert ref.shape == CFG.image_shape == (48, 32, 3) and ref.dtype == np.uint8
    assert np.array_equal(renderer.render(depth), ref)
    pair = renderer.render_pair(np.zeros((2, CFG.rows, CFG.cols)))
    assert pair.shape == (2, 48, 32, 3) and np.array_equal(pair[0], ref) and np.array_equal(pair[1], ref)
    assert ref.std(axis=(0, 1)).min() > 3.0  # a lit background with colour gradients, not a flat grey


def test_sphere_press_reads_its_depth_and_place() -> None:
    y, z = 0.003, -0.005
    depth = _press(0.0005, y, z)
    u, v = taxel_grid(CFG)
    r, c = np.unravel_index(np.argmax(depth), depth.shape)
    assert abs(u[r] - z) <= CFG.pitch_m[0] and abs(v[c] - y) <= CFG.pitch_m[1]  # rows: tool z, cols: tool y
    assert depth.max() == pytest.approx(0.0005, rel=0.15)  # the taxel nearest the pole
    assert np.all(depth >= 0.0) and np.all(depth <= CFG.range_m)


def test_sphere_press_makes_a_blob_that_grows_with_depth() -> None:
    y, z = 0.003, -0.005
    renderer = DigitRenderer(CFG)
    ref = renderer.reference()
    u, v = taxel_grid(CFG)
    # the sphere's centre in image pixels (pixel centres at (taxel index + 0.5) · upsample - 0.5)
    s = CFG.upsample
    row_px = ((z - u[0]) / CFG.pitch_m[0] + 0.5) * s - 0.5
    col_px = ((y - v[0]) / CFG.pitch_m[1] + 0.5) * s - 0.5
    areas = []
    for press in (0.0003, 0.0009):
        diff = _diff(renderer.render(_press(press, y, z)), ref)
        rr, cc = np.indices(diff.shape)
        centroid = np.array([(rr * diff).sum(), (cc * diff).sum()]) / diff.sum()
        assert np.abs(centroid - [row_px, col_px]).max() < 1.5 * s  # within a taxel and a half
        areas.append(int((diff > 15).sum()))
    assert areas[0] > 10 and areas[1] > 1.5 * areas[0]


# ---- in the block cell ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sl_env() -> BlockPlaceEnv:
    cfg = BlockPlaceConfig(cell=BlockCellConfig(tactile=CFG))
    return BlockPlaceEnv(task_structures(5, DEV_SEED, cfg), cfg)


def _pad_forces(env: BlockPlaceEnv) -> np.ndarray:
    """The normal force on each pad [N]."""
    cell = env.cell
    m, d = cell.model, cell.data
    f, total = np.zeros(6), np.zeros(2)
    for i in range(d.ncon):
        con = d.contact[i]
        for k, g in enumerate(cell.pad_geoms):
            if g in (con.geom1, con.geom2):
                mujoco.mj_contactForce(m, d, i, f)
                total[k] += f[0]
    return total


def test_held_block_sinks_into_the_gel_on_both_fingers(sl_env: BlockPlaceEnv) -> None:
    cell = sl_env.cell
    ref = DigitRenderer(CFG).reference()
    for seed in range(3):
        sl_env.reset(seed=seed)
        depth = cell.tactile_depth()
        images = cell.tactile_images()
        assert images.shape == (2, 48, 32, 3) and images.dtype == np.uint8
        for k in range(2):
            touched = depth[k][depth[k] > 1e-5]
            assert touched.size > 0.1 * depth[k].size  # a patch, not a point
            assert 0.0003 < np.median(touched) < 0.0010  # sinks 0.3–1 mm into the gel
            assert _diff(images[k], ref).mean() > 5.0
        stiffness = _pad_forces(sl_env) / np.array([np.median(d[d > 1e-5]) for d in depth])  # [N/m]
        assert np.all((stiffness > 40e3) & (stiffness < 300e3))  # tens of N/mm
        noisy = cell.tactile_depth(np.random.default_rng(0))
        assert 0 < np.abs(noisy - depth).mean() < 3 * CFG.noise_m


def test_symmetric_grasp_gives_mirror_consistent_images() -> None:
    # the plain brick: the two faces a grasp presses are alike, so both pads see the same imprint
    cfg = BlockPlaceConfig(cell=BlockCellConfig(tactile=CFG), block="module")
    env = BlockPlaceEnv(task_structures(5, DEV_SEED, cfg), cfg)
    ref = DigitRenderer(CFG).reference()
    for seed in range(3):
        env.reset(seed=seed)
        left, right = env.cell.tactile_images()
        contact = min(_diff(left, ref).mean(), _diff(right, ref).mean())
        assert contact > 5.0
        assert _diff(left, right).mean() < 0.1 * contact


def test_pushing_the_held_block_changes_the_images(sl_env: BlockPlaceEnv) -> None:
    cell = sl_env.cell
    sl_env.reset(seed=1)
    hold = np.zeros(6)
    cell.step(hold, 1.0)
    before = cell.tactile_images()
    cell.step(hold, 1.0)
    still = cell.tactile_images()
    body = cell.block_body[1]
    _, tool = cell.tcp()
    cell.data.xfrc_applied[body, 3:] = 0.25 * tool[:, 0]  # 0.25 N·m about the closing axis
    cell.data.xfrc_applied[body, :3] = -20.0 * tool[:, 2]  # 20 N up into the hand
    for _ in range(3):
        cell.step(hold, 1.0)
    cell.data.xfrc_applied[body] = 0.0
    pushed = cell.tactile_images()
    drift = _diff(still, before).mean()
    change = min(_diff(pushed[k], still[k]).mean() for k in range(2))
    assert change > 2.0 and change > 5.0 * drift


def test_sensing_once_a_control_step_reads_as_every_step() -> None:
    # the joining task's 15 Hz, 30 physics steps; the sensors run on the last one only
    cfg = BlockPlaceConfig(cell=BlockCellConfig(control_hz=15.0, timestep_s=1.0 / 450.0, tactile=CFG))
    envs = [BlockPlaceEnv(task_structures(3, DEV_SEED, cfg), cfg) for _ in range(2)]
    for env in envs:
        env.reset(seed=2)
    a, b = envs[0].cell, envs[1].cell
    assert np.array_equal(a.tactile_depth(), b.tactile_depth()) and a.tactile_depth().max() > 0
    vel = np.array([0.05, -0.05, 0.05, 0.0, 0.05, 0.0])
    for _ in range(3):
        a.step(vel, 1.0)
        b.data.ctrl[b.arm_act] = vel
        mujoco.mj_step(b.model, b.data, nstep=b.cfg.substeps)  # sensors on every physics step
    assert np.array_equal(a.data.qpos, b.data.qpos)
    assert np.array_equal(a.data.sensordata, b.data.sensordata)
    assert a.model.opt.disableflags == b.model.opt.disableflags


def test_cell_without_tactile_has_no_sensor(sl_env: BlockPlaceEnv) -> None:
    cfg = BlockPlaceConfig()
    env = BlockPlaceEnv(task_structures(3, DEV_SEED, cfg), cfg)
    m = env.cell.model
    assert env.cell.tactile is None
    assert not any(m.mesh(i).name.endswith("_taxels") for i in range(m.nmesh))
    assert m.nsensor == 2  # the wrist's F/T pair only
    assert m.nsensor == sl_env.cell.model.nsensor - 2
    with pytest.raises(ConfigError, match="no tactile sensors"):
        env.cell.tactile_images()


# ---- configuration -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rows": 1}, "at least 2 × 2"),
        ({"extent_m": (0.0, 0.02)}, "extent_m"),
        ({"solref": (0.0, 1.0)}, "solref"),
        ({"solimp": (0.9, 1.0, 0.001, 0.5, 2.0)}, "solimp"),
        ({"range_m": 0.0}, "range_m"),
        ({"noise_m": -1e-6}, "noise_m"),
        ({"upsample": 0}, "upsample"),
        ({"spread_m": -0.001}, "spread_m"),
    ],
)
def test_config_validation(kwargs: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ConfigError, match=message):
        TactileConfig(**kwargs)


def test_grid_must_fit_the_pad_and_depths_the_grid() -> None:
    spec = mujoco.MjSpec()
    finger = spec.worldbody.add_body(name="finger", pos=[FINGER_X, 0.0, 0.0])
    finger.add_geom(name="pad", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PAD_HALF))
    with pytest.raises(ConfigError, match="does not fit"):
        add_tactile(spec, "pad", "digit", TactileConfig(extent_m=(0.040, 0.020)))
    with pytest.raises(ConfigError, match="depths must be"):
        DigitRenderer(CFG).render_pair(np.zeros((2, 8, 8)))
