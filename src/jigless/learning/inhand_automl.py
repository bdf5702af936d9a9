"""The in-hand error model of seed 003 (§3, §4.2): data hygiene, then one AutoML-selected regressor per axis.

The training set is D_n = {P̂, ε_in-hand}: the first grasp-pose estimate P̂ = (x, y) [m] and the in-hand error
the corrective strategies measured (eq. 1, 3, 4), both in the robot base frame. :func:`fit` cleans it
(:func:`clean`: atypical samples out by the IQR rule of McGill et al. [31], then a k-means cap on its size),
standardises inputs and targets, and runs FLAML's ``AutoML`` once per axis over the paper's model families
(:data:`PAPER_FAMILIES`; the paper used PyCaret) with the MAE metric and 10-fold cross-validation. The
result, an :class:`InhandModel`, predicts ε*_in-hand = f(P̂) (eq. 2) and carries the score vector
S = {R², MAE} per axis from a 10-fold ``cross_val_predict`` of the selected estimator.

Oracle wall: everything here is a function of D_n alone; no simulator or cell object enters.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.base import clone
from sklearn.cluster import KMeans
from sklearn.metrics import mean_absolute_error, r2_score
from sklearn.model_selection import KFold, cross_val_predict

from jigless.errors import ConfigError, JiglessError

Array = NDArray[np.float64]

MIN_SAMPLES = 8
"""Samples before the first training (seed 003 §4.3: "after the initial eight samples")."""

PAPER_FAMILIES: dict[str, str] = {
    "lr": "linear regression",
    "ridge": "ridge regression",
    "rf": "random forest",
    "xgboost": "gradient boosting",
    "svr": "support vector regression",
    "quantile": "quantile regression",
    "kneighbor": "k-nearest neighbours",
}
"""FLAML learner name → the seed 003 §4.2 family it stands for (rf, xgboost, kneighbor are FLAML's own)."""

MIN_SPAN_M = 1e-9
"""An input axis whose standard deviation is below this [m] cannot be standardised: degenerate data."""


class InhandDataError(JiglessError):
    """The training set cannot give a model: too few usable samples, non-finite or degenerate values."""


@dataclass(frozen=True)
class Samples:
    """A training set D_n = {P̂, ε_in-hand}.

    Attributes:
        p_hat: first grasp-pose estimates P̂, shape (n, 2), (x, y) [m] in the robot base frame.
        eps_inhand: the measured in-hand errors ε_in-hand, shape (n, 2) [m].
    """

    p_hat: Array
    eps_inhand: Array

    def __post_init__(self) -> None:
        for name in ("p_hat", "eps_inhand"):
            a = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1, 2)
            object.__setattr__(self, name, a)
        if len(self.p_hat) != len(self.eps_inhand):
            raise InhandDataError(f"{len(self.p_hat)} poses P̂ but {len(self.eps_inhand)} errors ε_in-hand")
        if not (np.isfinite(self.p_hat).all() and np.isfinite(self.eps_inhand).all()):
            raise InhandDataError("non-finite values in the training set")

    def __len__(self) -> int:
        return len(self.p_hat)

    def subset(self, index: NDArray[Any]) -> Samples:
        """The samples at ``index`` (a boolean mask or integer indices)."""
        return Samples(self.p_hat[index], self.eps_inhand[index])


@dataclass(frozen=True)
class AutoMLConfig:
    """Data hygiene and AutoML settings.

    Attributes:
        min_samples: fewest clean samples that give a model.
        max_samples: the k-means cap on the training set's size.
        iqr_k: the IQR rule's whisker, in IQRs beyond the quartiles (McGill et al.: 1.5).
        n_splits: cross-validation folds (the paper: 10; fewer when there are fewer samples).
        max_iter: FLAML trials per axis, over all learners (round robin).
        time_budget_s: FLAML's wall-clock budget per axis [s]; ``max_iter`` should bind first (determinism).
        estimators: the FLAML learners searched, a subset of :data:`PAPER_FAMILIES`.
    """

    min_samples: int = MIN_SAMPLES
    max_samples: int = 200
    iqr_k: float = 1.5
    n_splits: int = 10
    max_iter: int = 28
    time_budget_s: float = 60.0
    estimators: tuple[str, ...] = tuple(PAPER_FAMILIES)

    def __post_init__(self) -> None:
        if self.min_samples < 3 or self.max_samples < self.min_samples:
            raise ConfigError(f"need 3 ≤ min_samples ≤ max_samples: {self.min_samples}, {self.max_samples}")
        if self.iqr_k <= 0 or self.n_splits < 2 or self.max_iter < 1 or self.time_budget_s <= 0:
            raise ConfigError("iqr_k, time_budget_s must be > 0; n_splits ≥ 2; max_iter ≥ 1")
        unknown = sorted(set(self.estimators) - set(PAPER_FAMILIES))
        if unknown or not self.estimators:
            raise ConfigError(f"estimators {unknown or '()'} not among {', '.join(PAPER_FAMILIES)}")


@dataclass(frozen=True)
class AxisScore:
    """The score vector S = {R², MAE} of one axis's selected model, from 10-fold cross-validation.

    Attributes:
        r2: coefficient of determination (1 is perfect).
        mae_m: mean absolute error of the predicted in-hand error [m].
    """

    r2: float
    mae_m: float


@dataclass(frozen=True)
class InhandModel:
    """The selected models f = (f_x, f_y) of eq. 2, with their scores and training inputs.

    Attributes:
        estimators: the fitted scikit-learn-compatible regressors, x then y, on standardised data.
        names: their FLAML learner names (keys of :data:`PAPER_FAMILIES`).
        scores: S per axis.
        train_inputs: the clean training set's P̂, shape (n, 2) [m], for the data-drift check.
        x_mean, x_std: input standardisation (2,) [m]; y_mean, y_std: target standardisation (2,) [m].
        n_rejected: samples the IQR rule removed; n_capped: samples the k-means cap removed.
        train_wall_s: wall time of :func:`fit` [s] (never cycle time).
        fresh_inputs: for a model adapted to a changed cell (:func:`jigless.learning.inhand_transfer.adapt`)
            the P̂ of the samples taken since the change, shape (m, 2) [m]; None for a model trained from
            scratch on its ``train_inputs``.
    """

    estimators: tuple[Any, Any]
    names: tuple[str, str]
    scores: tuple[AxisScore, AxisScore]
    train_inputs: Array
    x_mean: Array
    x_std: Array
    y_mean: Array
    y_std: Array
    n_rejected: int
    n_capped: int
    train_wall_s: float
    fresh_inputs: Array | None = None

    @property
    def adapted(self) -> bool:
        """Whether this model was adapted to a changed cell (not trained from scratch)."""
        return self.fresh_inputs is not None

    @property
    def n_samples(self) -> int:
        """Samples the model was trained on (after hygiene)."""
        return len(self.train_inputs)

    def predict(self, p_hat: Array) -> Array:
        """ε*_in-hand = f(P̂) [m] for one pose (2,) or many (n, 2); the shape follows the input."""
        p = np.asarray(p_hat, dtype=np.float64)
        x = (p.reshape(-1, 2) - self.x_mean) / self.x_std
        cols = [np.asarray(est.predict(x), dtype=np.float64) for est in self.estimators]
        eps = np.stack(cols, axis=1) * self.y_std + self.y_mean
        return eps.reshape(p.shape)


def reject_atypical(samples: Samples, k: float = 1.5) -> NDArray[np.bool_]:
    """The IQR rule on each target axis: keep ε within [Q1 − k·IQR, Q3 + k·IQR] on both x and y.

    Returns the mask of samples kept. The rule is affine-invariant, so normalising first changes nothing.
    """
    q1, q3 = np.percentile(samples.eps_inhand, [25.0, 75.0], axis=0)
    iqr = q3 - q1
    inside = (samples.eps_inhand >= q1 - k * iqr) & (samples.eps_inhand <= q3 + k * iqr)
    return np.asarray(inside.all(axis=1))


def cap_by_kmeans(samples: Samples, max_samples: int, seed: int) -> NDArray[np.intp]:
    """Indices of at most ``max_samples`` samples spread over the input space: k-means on standardised P̂
    (k = ``max_samples``, seeded), keeping each cluster's member nearest its centroid; sorted."""
    if len(samples) <= max_samples:
        return np.arange(len(samples))
    x = (samples.p_hat - samples.p_hat.mean(0)) / np.maximum(samples.p_hat.std(0), MIN_SPAN_M)
    km = KMeans(n_clusters=max_samples, n_init=3, random_state=seed).fit(x)
    keep: list[int] = []
    for c, centre in enumerate(km.cluster_centers_):
        members = np.flatnonzero(km.labels_ == c)
        if len(members):
            keep.append(int(members[np.argmin(np.linalg.norm(x[members] - centre, axis=1))]))
    rest = [i for i in range(len(samples)) if i not in set(keep)]
    keep += rest[: max_samples - len(keep)]  # empty clusters (duplicate inputs): fill in input order
    return np.sort(np.asarray(keep, dtype=np.intp))


def clean(samples: Samples, config: AutoMLConfig, seed: int) -> tuple[Samples, int, int]:
    """Data hygiene (seed 003 §4.2): the IQR rule, then the k-means cap.

    Returns the clean set and the numbers of samples rejected by each step.
    """
    kept = samples.subset(reject_atypical(samples, config.iqr_k))
    capped = kept.subset(cap_by_kmeans(kept, config.max_samples, seed))
    return capped, len(samples) - len(kept), len(kept) - len(capped)


def _automl_axis(x: Array, y: Array, config: AutoMLConfig, seed: int) -> tuple[Any, str]:
    """FLAML's AutoML on one axis (standardised data): the refitted best estimator and its learner name."""
    from flaml import AutoML

    from jigless.learning.inhand_learners import CUSTOM_LEARNERS

    logging.getLogger("flaml").setLevel(logging.WARNING)
    automl = AutoML()
    for name, learner in CUSTOM_LEARNERS.items():
        automl.add_learner(name, learner)
    automl.fit(
        X_train=x,
        y_train=y,
        task="regression",
        metric="mae",
        eval_method="cv",
        n_splits=min(config.n_splits, len(x)),
        estimator_list=list(config.estimators),
        max_iter=config.max_iter,
        time_budget=config.time_budget_s,
        learner_selector="roundrobin",  # FLAML's default picks learners by measured time: not reproducible
        retrain_full=True,
        seed=seed,
        n_jobs=1,
        verbose=0,
        mlflow_logging=False,
    )
    return automl.model.estimator, str(automl.best_estimator)


def _cv_score(estimator: Any, x: Array, y: Array, n_splits: int, seed: int, scale: float) -> AxisScore:
    """S = {R², MAE} from a k-fold ``cross_val_predict`` of an unfitted copy of the selected estimator."""
    folds = KFold(n_splits=min(n_splits, len(x)), shuffle=True, random_state=seed)
    pred = cross_val_predict(clone(estimator), x, y, cv=folds)
    return AxisScore(r2=float(r2_score(y, pred)), mae_m=float(mean_absolute_error(y, pred)) * scale)


def fit(samples: Samples, config: AutoMLConfig | None = None, seed: int = 0) -> InhandModel:
    """Train the in-hand error model on D_n; deterministic for a seed.

    Raises:
        InhandDataError: fewer than ``config.min_samples`` samples survive hygiene, or P̂ does not vary along
            an axis (nothing to standardise or learn from).
    """
    cfg = config or AutoMLConfig()
    start = time.perf_counter()
    data, n_rejected, n_capped = clean(samples, cfg, seed)
    if len(data) < cfg.min_samples:
        raise InhandDataError(
            f"{len(data)} usable samples ({n_rejected} atypical of {len(samples)}); need {cfg.min_samples}"
        )
    x_mean, x_std = data.p_hat.mean(0), data.p_hat.std(0)
    if (x_std < MIN_SPAN_M).any():
        raise InhandDataError(f"degenerate inputs: P̂ varies by {x_std.min():.3g} m along an axis")
    y_mean, y_std = data.eps_inhand.mean(0), data.eps_inhand.std(0)
    y_std = np.where(y_std > 0, y_std, 1.0)
    x = (data.p_hat - x_mean) / x_std
    estimators, names, scores = [], [], []
    for axis in range(2):
        y = (data.eps_inhand[:, axis] - y_mean[axis]) / y_std[axis]
        estimator, name = _automl_axis(x, y, cfg, seed)
        estimators.append(estimator)
        names.append(name)
        scores.append(_cv_score(estimator, x, y, cfg.n_splits, seed, float(y_std[axis])))
    return InhandModel(
        estimators=(estimators[0], estimators[1]),
        names=(names[0], names[1]),
        scores=(scores[0], scores[1]),
        train_inputs=data.p_hat,
        x_mean=x_mean,
        x_std=x_std,
        y_mean=y_mean,
        y_std=y_std,
        n_rejected=n_rejected,
        n_capped=n_capped,
        train_wall_s=time.perf_counter() - start,
    )
