"""Seed 002's learning-rate schedule (§3.4.2): 10^−4.5, divided by √10 at 40, 60, 80, 90 and 95 % of the
run, as SB3's ``learning_rate`` callable (:class:`StepDecay`)."""

from __future__ import annotations

from dataclasses import dataclass

LR0 = 10**-4.5
"""The paper's initial learning rate."""
LR_MILESTONES = (0.4, 0.6, 0.8, 0.9, 0.95)
"""Fractions of the run after which the learning rate is divided by √10."""
LR_FACTOR = 10**-0.5
"""The decay factor at each milestone (1/√10)."""


def paper_lr(
    done: float, lr0: float = LR0, milestones: tuple[float, ...] = LR_MILESTONES, factor: float = LR_FACTOR
) -> float:
    """The learning rate once fraction ``done`` (0–1) of the run's steps is done: ``lr0`` times ``factor``
    per milestone reached (a milestone counts from the step it is reached on)."""
    return lr0 * factor ** sum(done >= m - 1e-12 for m in milestones)


@dataclass(frozen=True)
class StepDecay:
    """SB3's learning-rate schedule: a callable of ``progress_remaining`` (1 at the start, 0 at the end,
    computed by SB3 on the whole step budget) giving :func:`paper_lr` of ``1 − progress_remaining``."""

    lr0: float = LR0
    milestones: tuple[float, ...] = LR_MILESTONES
    factor: float = LR_FACTOR

    def __call__(self, progress_remaining: float) -> float:
        return paper_lr(1.0 - progress_remaining, self.lr0, self.milestones, self.factor)


__all__ = ["LR0", "LR_FACTOR", "LR_MILESTONES", "StepDecay", "paper_lr"]
