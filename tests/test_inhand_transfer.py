"""A drifted cell's model from the one before the drift: the old model plus an offset fit to the new samples,
scored by leave-one-out on them; and a run that deploys it after the stale-data rule restarts its
training set (or, without transfer, waits for a model of the new samples alone)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from jigless.learning.inhand_automl import AutoMLConfig, InhandDataError, InhandModel, Samples, fit
from jigless.learning.inhand_transfer import OFFSET_SUFFIX, adapt
from jigless.runs.inhand_run import InhandRun
from jigless.runs.inhand_setup import InhandRunConfig
from jigless.runs.sample_store import CycleRow
from jigless.skills.inhand_correction import Action, Thresholds, decide, meets_score, vouched_prediction

FAST = AutoMLConfig(max_iter=7, n_splits=3, estimators=("lr", "ridge"))
CENTRE, HALF = np.array([0.45, -0.16]), np.array([0.06, 0.05])
"""The seed 003 cell's pick area [m]."""
SHIFT = np.array([0.3e-3, -0.5e-3])
"""A rigid drift's change of every label [m]."""


def _field(p: np.ndarray) -> np.ndarray:
    """A smooth in-hand error over the pick area [m] (a few tenths of a millimetre, mostly linear)."""
    u = (p - CENTRE) / HALF
    return 1e-3 * np.stack([0.1 + 0.05 * u[..., 0], -0.2 + 0.3 * u[..., 1] + 0.1 * u[..., 0]], axis=-1)


def _poses(rng: np.random.Generator, n: int) -> np.ndarray:
    return CENTRE + rng.uniform(-1.0, 1.0, (n, 2)) * HALF


def _samples(p: np.ndarray, rng: np.random.Generator, shift=(0.0, 0.0), sign=1.0) -> Samples:
    return Samples(p, sign * _field(p) + np.asarray(shift) + rng.normal(0.0, 5e-6, p.shape))


@pytest.fixture(scope="module")
def prior() -> InhandModel:
    rng = np.random.default_rng(5)
    return fit(_samples(_poses(rng, 80), rng), FAST, seed=0)  # (covers the area: T_datadrift 15 mm)


def test_a_rigid_drift_is_learned_from_three_new_samples(prior):
    rng = np.random.default_rng(6)
    fresh = _samples(_poses(rng, 3), rng, SHIFT)
    model = adapt(prior, fresh)
    assert all(n.endswith(OFFSET_SUFFIX) for n in model.names)
    assert model.n_samples == prior.n_samples + 3 and model.fresh_inputs is not None
    np.testing.assert_array_equal(model.fresh_inputs, fresh.p_hat)
    p = _poses(np.random.default_rng(7), 50)  # poses it never saw
    assert np.abs(model.predict(p) - (_field(p) + SHIFT)).max() < 0.03e-3
    assert np.abs(prior.predict(p) - _field(p)).max() < 0.03e-3  # (the prior is untouched)
    assert all(s.mae_m < 0.03e-3 and s.r2 > 0.9 for s in model.scores)
    assert meets_score(model, Thresholds())


def test_a_drift_that_changes_the_errors_shape_fails_t_score(prior):
    rng = np.random.default_rng(8)
    model = adapt(prior, _samples(_poses(rng, 6), rng, SHIFT, sign=-1.0))  # the field turned over
    assert not meets_score(model, Thresholds())
    assert min(s.r2 for s in model.scores) < 0.0


def test_an_adapted_model_needs_fresh_samples_and_a_prior_trained_from_scratch(prior):
    rng = np.random.default_rng(9)
    with pytest.raises(InhandDataError, match="fresh samples"):
        adapt(prior, _samples(_poses(rng, 2), rng, SHIFT))
    once = adapt(prior, _samples(_poses(rng, 4), rng, SHIFT))
    with pytest.raises(InhandDataError, match="from scratch"):
        adapt(once, _samples(_poses(rng, 4), rng, SHIFT))


def _row(p: np.ndarray, eps: np.ndarray, star: np.ndarray | None, model_id: int | None) -> CycleRow:
    """A corrective cycle's row whose label is ``eps`` (a search found the hole) [m]."""
    return CycleRow(
        p,
        np.zeros(2),
        Action.CORRECTIVE.value,
        "score",
        "ok",
        5.0,
        9.0,
        14.0,
        p_hat_i=p - eps,
        p_lissajous=np.zeros(2),
        eps_picking=eps,
        eps_placing=np.zeros(2),
        eps_inhand=eps,
        eps_star=star,
        model_id=model_id,
    )


@pytest.mark.parametrize("transfer", [True, False])
def test_after_two_misses_the_run_deploys_the_old_model_plus_an_offset_from_the_third_sample(
    prior, tmp_path, transfer
):
    """The stale-data rule restarts the training set after two labels the vouched model misses by more than
    the fit; the third new label gives an adapted model that meets T_score and deploys — with transfer
    off the cell waits for a model of the new samples alone (eight of them)."""
    cfg = InhandRunConfig(cycles=10, seed=41, automl=FAST, worker="thread", transfer=transfer)
    run = InhandRun(cfg, tmp_path / "run")
    try:
        th = cfg.thresholds
        prior_id = run.store.add_model(prior, 0)
        run.model, run.model_id = prior, prior_id
        rng = np.random.default_rng(10)
        for p in _poses(rng, 3):
            eps = _field(p) + SHIFT
            star = vouched_prediction(p, run.model, th)  # (what the cycle checks its label against)
            row = _row(p, eps, star, run.model_id if run.model is not None else None)
            run.learn(replace(row, cycle=run.store.append(row)))
        assert run.stale.since == 0 and run.stale.misses == 0  # (restarted at the first miss)
        p_new = _poses(rng, 1)[0]
        d = decide(p_new, run.model, th)
        if transfer:
            assert run.model is not None and run.model.fresh_inputs is not None
            assert run.prior is not None and run.prior.fresh_inputs is None
            assert d.action is Action.DEPLOY and d.eps_star is not None
            assert np.abs(d.eps_star - (_field(p_new) + SHIFT)).max() < 0.03e-3
            assert run.store.model_rows()[-1]["name_y"].endswith(OFFSET_SUFFIX)
        else:
            assert run.model is None and d.action is not Action.DEPLOY
    finally:
        run.close()
