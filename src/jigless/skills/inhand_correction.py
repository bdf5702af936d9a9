"""Seed 003's in-hand error correction: the labels (eq. 1–4) and the deployment decision (Figure 3, §5).

Poses are 2-D, P = (x, y) [m] in the robot base frame, as numpy arrays of shape (2,): z and the tool
orientation are fixed (tool perpendicular to the table, §4.1). The quantities:

- P̂: the grasp pose estimated from the first image; P̂_i: after i picking-refinement steps (Figure 6).
- ε_picking = P̂ − P̂_i (eq. 3); ε_placing = P_Lissajous − P_taught (eq. 4), the pose where the Lissajous
  search inserted minus the taught hole pose; ε_in-hand = ε_picking + ε_placing.
- P = P̂ − ε_in-hand (eq. 1), the grasp pose that centres the part in the gripper; P* = P̂ − f(P̂) (eq. 2),
  the grasp pose the model gives. Signs: a part grasped at P̂_i sits at offset o from the tool; inserting it
  takes the tool to P_taught − o, so ε_placing = −o, and P = P̂_i − ε_placing = P̂_i + o is where the part is.

Oracle wall: every function here takes only P̂, P̂_i, the Lissajous end pose, the taught pose, the learner's
prediction and thresholds — pose estimates the robot made itself. No cell, world or part-pose object enters.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError
from jigless.learning.inhand_automl import MIN_SAMPLES, AxisScore

if TYPE_CHECKING:
    from collections.abc import Sequence

Pose2 = NDArray[np.float64]
"""A 2-D pose (x, y) [m], shape (2,)."""

WHEEL_RADIUS_M = 0.015
"""T_datadrift's default [m]: the wheel's radius. The paper writes "15 cm" (§4.3, §5), which no toy-car
wheel has; 15 mm is taken to be meant. Configure :class:`Thresholds` for another part."""

AXES = ("x", "y")


def _pose(p: Pose2, name: str) -> Pose2:
    a = np.asarray(p, dtype=np.float64)
    if a.shape != (2,) or not np.isfinite(a).all():
        raise ConfigError(f"{name} must be a finite (x, y) pose [m], got {a!r}")
    return a


def picking_error(p_hat: Pose2, p_hat_i: Pose2) -> Pose2:
    """ε_picking = P̂ − P̂_i (eq. 3) [m]: first estimate minus the refined one.

    When a deployed model grasped at P* without refinement, pass P* as ``p_hat_i`` (the pose grasped at).
    """
    return _pose(p_hat, "p_hat") - _pose(p_hat_i, "p_hat_i")


def placing_error(p_lissajous: Pose2, p_taught: Pose2) -> Pose2:
    """ε_placing = P_Lissajous − P_taught (eq. 4) [m]: where the search inserted minus the taught pose."""
    return _pose(p_lissajous, "p_lissajous") - _pose(p_taught, "p_taught")


def inhand_error(p_hat: Pose2, p_hat_i: Pose2, p_lissajous: Pose2, p_taught: Pose2) -> Pose2:
    """ε_in-hand = ε_picking + ε_placing [m], the label of the sample D = {P̂, ε_in-hand} (§3)."""
    return picking_error(p_hat, p_hat_i) + placing_error(p_lissajous, p_taught)


def corrected_pose(p_hat: Pose2, eps_inhand: Pose2) -> Pose2:
    """P = P̂ − ε_in-hand (eq. 1) [m]: the grasp pose that centres the part in the gripper."""
    return _pose(p_hat, "p_hat") - _pose(eps_inhand, "eps_inhand")


def model_pose(p_hat: Pose2, eps_star: Pose2) -> Pose2:
    """P* = P̂ − ε*_in-hand = P̂ − f(P̂) (eq. 2) [m]: the grasp pose the model gives."""
    return _pose(p_hat, "p_hat") - _pose(eps_star, "eps_star")


@dataclass(frozen=True)
class Thresholds:
    """The deployment thresholds of Figure 3 (seed 003 §4.3: T_score = {0.9, 0.1 mm}).

    Attributes:
        r2_min: T_R², the least cross-validated R² on each axis of ``r2_axes``.
        mae_max_m: T_MAE, the largest cross-validated MAE on each axis [m].
        datadrift_m: T_datadrift, the largest distance from P̂ to the nearest training P̂ [m].
        min_samples: training samples below which no model is trusted.
        r2_axes: the axes whose R² is asked (the paper: both). A parallel gripper centres a round part along
            its stroke (Figure 7), whatever the grasp pose there: that axis's error is erased in the hand,
            and a model of it only has to keep the part within the jaws (T_MAE). Where the stroke runs along
            world x (tool yaw 0), ``("y",)`` asks R² of the in-hand error's one degree of freedom only.
            ``()`` asks R² of no axis (T_MAE alone): R² is scale-free, so an error that hardly varies over
            the pick area — which a constant correction fixes — never reaches T_R² however small the MAE.
    """

    r2_min: float = 0.9
    mae_max_m: float = 1e-4
    datadrift_m: float = WHEEL_RADIUS_M
    min_samples: int = MIN_SAMPLES
    r2_axes: tuple[str, ...] = AXES

    def __post_init__(self) -> None:
        if not (self.r2_min <= 1.0 and self.mae_max_m > 0 and self.datadrift_m > 0 and self.min_samples >= 1):
            raise ConfigError(f"impossible thresholds: {self}")
        if set(self.r2_axes) - set(AXES):
            raise ConfigError(f"r2_axes must be some of {AXES} (or none), got {self.r2_axes}")


class InhandPredictor(Protocol):
    """What the decision reads of a trained model (:class:`jigless.learning.inhand_automl.InhandModel`)."""

    @property
    def n_samples(self) -> int: ...

    @property
    def scores(self) -> Sequence[AxisScore]: ...

    @property
    def train_inputs(self) -> NDArray[np.float64]: ...

    def predict(self, p_hat: Pose2) -> Pose2: ...


class Action(StrEnum):
    """What the cell does this cycle."""

    CORRECTIVE = "corrective"  # picking refinement + Lissajous search; the sample is stored
    DEPLOY = "deploy"  # grasp at P*, insert at the taught pose; no sample


class Branch(StrEnum):
    """Which branch of Figure 3 (or §5's fallback) decided."""

    NO_MODEL = "no_model"
    SCORE = "score"
    DRIFT = "drift"
    DEPLOY = "deploy"
    FALLBACK = "fallback"


class FailureStage(StrEnum):
    """Where a deployed model failed (§5)."""

    PICK = "pick"  # the part was not grasped at P*: refine, then search
    PLACE = "place"  # the part did not go in at the taught pose: search from there


@dataclass(frozen=True)
class Decision:
    """The outcome of Figure 3 for one cycle.

    Attributes:
        action: deploy the model or run the corrective strategies.
        branch: the branch that decided; ``reason`` says why in words.
        refine: run the picking refinement (Figure 6). search: run the Lissajous search (Figure 8).
        store_sample: the cycle's measured ε_in-hand goes into the training set.
        eps_star: the model's ε*_in-hand [m] (deploy and fallback), else None.
        p_star: P* [m] (deploy and fallback), else None.
        nearest_m: distance from P̂ to the nearest training P̂ [m], when it was computed.
    """

    action: Action
    branch: Branch
    reason: str
    refine: bool
    search: bool
    store_sample: bool
    eps_star: Pose2 | None = None
    p_star: Pose2 | None = None
    nearest_m: float | None = None


def _corrective(branch: Branch, reason: str, nearest_m: float | None = None) -> Decision:
    return Decision(Action.CORRECTIVE, branch, reason, True, True, True, nearest_m=nearest_m)


def decide(p_hat: Pose2, model: InhandPredictor | None, thresholds: Thresholds) -> Decision:
    """Figure 3: deploy the model only if both axes meet T_score and P̂ lies within T_datadrift of a training
    pose; otherwise run the corrective strategies and store the sample.

    Args:
        p_hat: the first grasp-pose estimate P̂ [m].
        model: the newest trained model, or None before the first one.
        thresholds: T_score, T_datadrift and the least number of samples.
    """
    p = _pose(p_hat, "p_hat")
    if model is None or model.n_samples < thresholds.min_samples:
        n = 0 if model is None else model.n_samples
        return _corrective(Branch.NO_MODEL, f"no model yet ({n} of {thresholds.min_samples} samples)")
    for axis, s in zip(AXES, model.scores, strict=True):
        if (axis in thresholds.r2_axes and s.r2 < thresholds.r2_min) or s.mae_m > thresholds.mae_max_m:
            return _corrective(
                Branch.SCORE,
                f"{axis} model fails T_score: R² {s.r2:.3f} (≥ {thresholds.r2_min}), "
                f"MAE {s.mae_m * 1e3:.3f} mm (≤ {thresholds.mae_max_m * 1e3:.3f})",
            )
    nearest = float(np.min(np.linalg.norm(np.asarray(model.train_inputs) - p, axis=1)))
    if nearest > thresholds.datadrift_m:
        return _corrective(
            Branch.DRIFT,
            f"data drift: P̂ is {nearest * 1e3:.1f} mm from the nearest sample "
            f"(T_datadrift {thresholds.datadrift_m * 1e3:.1f} mm)",
            nearest,
        )
    eps_star = _pose(model.predict(p), "the model's prediction")
    return Decision(
        Action.DEPLOY,
        Branch.DEPLOY,
        f"model deployed, nearest sample {nearest * 1e3:.1f} mm",
        refine=False,
        search=False,
        store_sample=False,
        eps_star=eps_star,
        p_star=p - eps_star,
        nearest_m=nearest,
    )


def meets_score(model: InhandPredictor | None, thresholds: Thresholds) -> bool:
    """Whether ``model`` has enough samples and meets T_score on every axis (:func:`decide`'s first two
    tests; the data-drift test is P̂'s, per cycle)."""
    if model is None or model.n_samples < thresholds.min_samples:
        return False
    return all(
        not (axis in thresholds.r2_axes and s.r2 < thresholds.r2_min) and s.mae_m <= thresholds.mae_max_m
        for axis, s in zip(AXES, model.scores, strict=True)
    )


def vouched_prediction(p_hat: Pose2, model: InhandPredictor | None, thresholds: Thresholds) -> Pose2 | None:
    """The model's ε*_in-hand for P̂ where the model vouches for itself — enough samples, every axis's
    cross-validated MAE within T_MAE, P̂ within T_datadrift of a training pose — else None. R² is not asked:
    this is the prediction a new label is checked against (a drifted cell shows as labels the model, accurate
    where it was trained, gets wrong), whether or not the model was deployed."""
    p = _pose(p_hat, "p_hat")
    if model is None or model.n_samples < thresholds.min_samples:
        return None
    if any(s.mae_m > thresholds.mae_max_m for s in model.scores):
        return None
    if float(np.min(np.linalg.norm(np.asarray(model.train_inputs) - p, axis=1))) > thresholds.datadrift_m:
        return None
    return _pose(model.predict(p), "the model's prediction")


def after_deployed_failure(decision: Decision, stage: FailureStage) -> Decision:
    """§5: a deployed model failed — fall back to the corrective strategies and store the sample.

    A failed pick refines and searches (the label is the ordinary eq. 3 + eq. 4); a failed insertion searches
    from the taught pose with the part grasped at P*, whose label is ``inhand_error(p_hat, p_star, ...)``.

    Raises:
        ConfigError: ``decision`` did not deploy the model.
    """
    if decision.action is not Action.DEPLOY:
        raise ConfigError(f"only a deployed model can fail; this cycle was {decision.branch}")
    then = "refine and search" if stage is FailureStage.PICK else "search"
    return Decision(
        Action.CORRECTIVE,
        Branch.FALLBACK,
        f"deployed model failed at {stage}: {then}",
        refine=stage is FailureStage.PICK,
        search=True,
        store_sample=True,
        eps_star=decision.eps_star,
        p_star=decision.p_star,
        nearest_m=decision.nearest_m,
    )
