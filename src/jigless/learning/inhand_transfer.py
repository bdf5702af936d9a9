"""A drifted cell's in-hand error model from the one before the drift (beyond seed 003's paper).

The paper adapts to a changed cell (a knocked camera, a shifted station, §5) by collecting new samples until
a model trained on them passes T_score again: at least eight corrective cycles, usually more. But the drifts
it names are rigid: a camera mount knocked by a degree moves every estimate the camera gives by nearly the
same amount wherever the wheel lies (from the first look's 0.4 m, a few millimetres: on development seed 3
every new label moved by 4–5 mm), and a station shifted along the fingers moves every label by the shift.
What the old model learned — how the error varies over the pick area, from the robot's mastering and the
camera's calibration — still holds; only its level moved.

:func:`adapt` therefore fits the new samples as the old model plus a constant offset per axis (their mean
residual) and scores it as the paper scores any model: leave-one-out cross-validation on the new samples
only, S = {R², MAE} per axis, against the same T_score. A drift that changed the error's shape shows as a
poor score, and the cell keeps its corrective strategies until a model trained on new data alone passes.

Oracle wall: a function of the stored samples and the stored model alone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from sklearn.metrics import mean_absolute_error, r2_score

from jigless.learning.inhand_automl import AxisScore, InhandDataError, InhandModel, Samples

MIN_TRANSFER_SAMPLES = 3
"""New samples before an adapted model is scored (leave-one-out needs a few to mean anything)."""
OFFSET_SUFFIX = "+offset"
"""An adapted model's learner names: the prior's, with this appended."""


def adapt(prior: InhandModel, fresh: Samples, min_samples: int = MIN_TRANSFER_SAMPLES) -> InhandModel:
    """The model ``prior`` plus the constant offset [m] that fits ``fresh`` (samples taken since the cell
    changed), scored by leave-one-out cross-validation on ``fresh``.

    The result predicts ``prior.predict(P̂) + offset``; its ``train_inputs`` are the prior's and the fresh
    poses (the prior's shape holds where it was trained), ``fresh_inputs`` the fresh ones.

    Raises:
        InhandDataError: fewer than ``min_samples`` fresh samples, or ``prior`` is itself adapted (adapt the
            model it came from).
    """
    n = len(fresh)
    if n < max(2, min_samples):
        raise InhandDataError(f"{n} fresh samples; an adapted model needs {max(2, min_samples)}")
    if prior.adapted:
        raise InhandDataError("adapt the model trained from scratch, not one adapted already")
    base = np.asarray(prior.predict(fresh.p_hat), dtype=np.float64).reshape(-1, 2)
    resid = fresh.eps_inhand - base
    offset = resid.mean(axis=0)
    loo = base + (resid.sum(axis=0) - resid) / (n - 1)  # each sample predicted without its own residual
    scores = tuple(
        AxisScore(
            r2=float(r2_score(fresh.eps_inhand[:, a], loo[:, a])),
            mae_m=float(mean_absolute_error(fresh.eps_inhand[:, a], loo[:, a])),
        )
        for a in range(2)
    )
    return replace(
        prior,
        names=(prior.names[0] + OFFSET_SUFFIX, prior.names[1] + OFFSET_SUFFIX),
        scores=(scores[0], scores[1]),
        train_inputs=np.vstack([prior.train_inputs, fresh.p_hat]),
        y_mean=prior.y_mean + offset,
        train_wall_s=0.0,
        fresh_inputs=fresh.p_hat.copy(),
    )
