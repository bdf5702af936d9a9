"""Gymnasium environments of the learning tasks, registered as ``jigless/...`` ids on import; the
trainers use them. Add one by writing its module and one :data:`ENVS` entry.

>>> import gymnasium, jigless.envs
>>> env = gymnasium.make("jigless/Grasp-v0")  # the bundled stack4-plastic sample by default
"""

from __future__ import annotations

import gymnasium

ENVS: dict[str, tuple[str, str]] = {
    "jigless/Grasp-v0": (
        "jigless.envs.grasp:GraspEnv",
        "seed 000 grasp: slot heightmap → pixel, rotation",
    ),
    "jigless/Place-v0": ("jigless.envs.place:PlaceEnv", "seed 000 place: area heightmap → pixel, rotation"),
    "jigless/Insertion-v0": (
        "jigless.envs.insertion:InsertionEnv",
        "precision insertion: wrench, pose → step",
    ),
    "jigless/BlockPlace-v0": (
        "jigless.envs.block_place:BlockPlaceEnv",
        "seed 002 block placing: joints, tracked blocks, goal → joint velocities, gripper",
    ),
    "jigless/BlockPlaceResidual-v0": (
        "jigless.envs.block_residual:BlockPlaceResidualEnv",
        "seed 002 block placing as a bounded correction to the observation-only servo's commands",
    ),
    "jigless/BlockJoin-v0": (
        "jigless.envs.block_join:BlockJoinEnv",
        "seed 002 tactile joining at 1 mm: tactile images, TCP, tracked blocks → Cartesian velocity, release",
    ),
}
"""Registry: Gymnasium id -> (entry point, one line of what it is)."""

for _id, (_entry, _doc) in ENVS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry, disable_env_checker=False)

__all__ = ["ENVS"]
