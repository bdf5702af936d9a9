"""Model-predictive control by the cross-entropy method (seed 002 §3.6).

Each decision samples ``samples`` Gaussian action sequences (H, A), clipped to the command box [-1, 1]^A,
scores them all with one call of a batched cost function, keeps the ``elites`` cheapest, refits a diagonal
Gaussian to them and repeats ``iterations`` times. One MPC decision therefore costs ``iterations`` batched
model calls (4 × 256 sequences by default); the controller applies the first action of the returned plan and
passes the plan back as ``warm`` at the next decision, where it is shifted one step ahead.

Pure numpy; the randomness is the generator given to :class:`CEMPlanner`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError

ACTION_LOW, ACTION_HIGH = -1.0, 1.0
"""The command box every action component is clipped to (normalised Cartesian velocity)."""
OUTPUTS = ("mean", "best")
"""What a decision returns: the final Gaussian mean or the cheapest sequence seen."""

CostFn = Callable[[NDArray[np.float64]], NDArray[Any]]
"""Cost of candidate plans (N, H, A) → (N,), lower is better; NaN counts as +∞."""


@dataclass(frozen=True)
class CEMConfig:
    """Cross-entropy-method settings.

    Attributes:
        samples: sequences sampled per iteration (one batched cost call).
        iterations: refits per decision.
        elites: cheapest sequences the Gaussian is refitted to.
        horizon: H, steps of a plan.
        init_std: standard deviation of the first iteration's Gaussian [action units].
        min_std: floor on the refitted standard deviation [action units].
        momentum: weight of the previous mean and std in a refit (0: the elites' alone).
        include_mean: score the current mean as one of the samples, so a decision never returns a plan
            costlier than the warm start.
        output: ``"mean"`` (the final Gaussian mean) or ``"best"`` (the cheapest sequence seen).
    """

    samples: int = 256
    iterations: int = 4
    elites: int = 25
    horizon: int = 3
    init_std: float = 0.5
    min_std: float = 0.05
    momentum: float = 0.0
    include_mean: bool = True
    output: str = "mean"

    def __post_init__(self) -> None:
        if self.samples < 1 or self.iterations < 1 or self.horizon < 1:
            raise ConfigError(
                f"samples, iterations and horizon must be ≥ 1, got {self.samples}, {self.iterations}, "
                f"{self.horizon}"
            )
        if not 1 <= self.elites <= self.samples:
            raise ConfigError(f"elites must be in [1, samples={self.samples}], got {self.elites}")
        if not self.init_std > 0.0:
            raise ConfigError(f"init_std must be > 0, got {self.init_std}")
        if not 0.0 <= self.min_std <= self.init_std:
            raise ConfigError(f"min_std must be in [0, init_std={self.init_std}], got {self.min_std}")
        if not 0.0 <= self.momentum < 1.0:
            raise ConfigError(f"momentum must be in [0, 1), got {self.momentum}")
        if self.output not in OUTPUTS:
            raise ConfigError(f"unknown CEM output {self.output!r}; valid: {', '.join(OUTPUTS)}")


class CEMResult(NamedTuple):
    """One decision: the plan returned (H, A), the cheapest sequence seen (H, A) and its cost, the final
    Gaussian's std (H, A), and the mean elite cost of each iteration."""

    plan: NDArray[np.float64]
    best: NDArray[np.float64]
    best_cost: float
    std: NDArray[np.float64]
    elite_costs: list[float]


def shift(plan: NDArray[np.floating[Any]]) -> NDArray[np.float64]:
    """The previous decision's plan (H, A) one step on: a_{t+1}..a_{t+H-1} then a zero action."""
    p = np.asarray(plan, dtype=np.float64)
    return np.concatenate([p[1:], np.zeros_like(p[:1])], 0)


class CEMPlanner:
    """Plans sequences of ``act_dim``-dimensional actions in [-1, 1] with the cross-entropy method."""

    def __init__(self, cfg: CEMConfig, act_dim: int, rng: np.random.Generator) -> None:
        if act_dim < 1:
            raise ConfigError(f"act_dim must be ≥ 1, got {act_dim}")
        self.cfg, self.act_dim, self.rng = cfg, act_dim, rng

    def plan(self, cost_fn: CostFn, warm: NDArray[np.floating[Any]] | None = None) -> NDArray[np.float64]:
        """The plan (H, A) of one decision (see :meth:`solve`)."""
        return self.solve(cost_fn, warm).plan

    def solve(self, cost_fn: CostFn, warm: NDArray[np.floating[Any]] | None = None) -> CEMResult:
        """One decision: ``iterations`` calls of ``cost_fn`` on ``samples`` sequences each.

        Args:
            cost_fn: cost (N,) of candidate plans (N, H, A); lower is better.
            warm: the previous decision's plan (H, A), shifted one step by :func:`shift` to seed the mean;
                None starts from zero actions.
        """
        c, shape = self.cfg, (self.cfg.horizon, self.act_dim)
        if warm is None:
            mean = np.zeros(shape)
        else:
            w = np.asarray(warm, dtype=np.float64)
            if w.shape != shape:
                raise ConfigError(f"warm plan must be {shape}, got {w.shape}")
            mean = np.clip(shift(w), ACTION_LOW, ACTION_HIGH)
        std = np.full(shape, c.init_std)
        best, best_cost = mean.copy(), np.inf
        elite_costs: list[float] = []
        for _ in range(c.iterations):
            x = mean + std * self.rng.standard_normal((c.samples, *shape))
            if c.include_mean:
                x[0] = mean
            x = np.clip(x, ACTION_LOW, ACTION_HIGH)
            cost = np.asarray(cost_fn(x), dtype=np.float64)
            if cost.shape != (c.samples,):
                raise ConfigError(f"cost_fn returned shape {cost.shape}, expected ({c.samples},)")
            cost = np.where(np.isnan(cost), np.inf, cost)
            order = np.argsort(cost, kind="stable")[: c.elites]
            elite = x[order]
            if cost[order[0]] < best_cost:
                best, best_cost = x[order[0]].copy(), float(cost[order[0]])
            elite_costs.append(float(np.mean(cost[order])))
            mean = c.momentum * mean + (1.0 - c.momentum) * elite.mean(0)
            std = np.maximum(c.momentum * std + (1.0 - c.momentum) * elite.std(0), c.min_std)
        out = mean if c.output == "mean" else best
        return CEMResult(np.clip(out, ACTION_LOW, ACTION_HIGH), best, best_cost, std, elite_costs)


__all__ = ["ACTION_HIGH", "ACTION_LOW", "OUTPUTS", "CEMConfig", "CEMPlanner", "CEMResult", "CostFn", "shift"]
