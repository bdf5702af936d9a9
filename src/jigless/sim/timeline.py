"""Where a cell's time goes: phases of simulated time, and the hook a recorder watches the cell through.

Every actuator primitive of :class:`jigless.sim.cell.Cell` runs inside :meth:`Timeline.primitive`, which
records a segment of simulated time under a phase name: the innermost phase a skill opened (``with
cell.phase("insert"): ...``), or else the primitive's own (``transfer`` for a collision-free move,
``approach`` for a straight one, ``contact`` for a compliant one, ``grasp`` for closing the jaws,
``release``, ``wait``). So the skills name what they are doing and the cell measures how long it took;
nothing is timed by hand. (A camera picture takes no simulated time: a look's cost is the move to its
camera pose, which the skills name ``look``.)

An :class:`Observer` (a replay's recorder: frames, the wrench trace) is called once per control step while
one is attached; with none attached the cell's loops pay one ``is None`` test per step.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Concatenate, ParamSpec, Protocol, TypeVar

P = ParamSpec("P")
R = TypeVar("R")

PHASES = (
    "transfer",
    "look",
    "grasp",
    "approach",
    "place",
    "search",
    "insert",
    "press",
    "contact",
    "release",
    "wait",
)
"""The phase names in the order reports list them (a skill may open others; they sort last)."""


class Observer(Protocol):
    """Watches a cell: called after every control step, and told the thresholds a skill acts on."""

    def on_step(self, cell: Any) -> None:
        """One control step has been simulated (``cell.time`` is its end [s])."""

    def annotate(self, name: str, value: float, time_s: float, phase: str) -> None:
        """A skill acts on the threshold ``name`` = ``value`` (units in the name: ``_n``, ``_nm``, ``_m``)
        from ``time_s`` [s] on, in ``phase``."""


@dataclass(frozen=True)
class Segment:
    """A stretch of simulated time [s] spent in one phase."""

    phase: str
    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


class Timeline:
    """The phases of one cell's simulated time, merged where one phase continues."""

    def __init__(self) -> None:
        self.segments: list[Segment] = []
        self._labels: list[str] = []
        self._depth = 0
        self.current = "wait"
        """The phase being simulated now (what a replay writes on its frames)."""

    @contextmanager
    def label(self, name: str) -> Iterator[None]:
        """Name what the primitives inside do."""
        self._labels.append(name)
        try:
            yield
        finally:
            self._labels.pop()

    def phase_for(self, default: str) -> str:
        """The phase a primitive whose own name is ``default`` records now."""
        return self._labels[-1] if self._labels else default

    @contextmanager
    def primitive(self, default: str, clock: Any) -> Iterator[None]:
        """Record the simulated time (``clock.time`` [s]) a primitive takes; a primitive inside another
        one (a grip's wait) is part of the outer one."""
        if self._depth:
            yield
            return
        name = self.phase_for(default)
        self._depth += 1
        before, self.current = self.current, name
        t0 = float(clock.time)
        try:
            yield
        finally:
            self._depth -= 1
            self.current = before if not self._labels else self._labels[-1]
            self._add(name, t0, float(clock.time))

    def _add(self, name: str, t0: float, t1: float) -> None:
        if t1 <= t0:
            return
        last = self.segments[-1] if self.segments else None
        if last is not None and last.phase == name and abs(last.end_s - t0) < 1e-9:
            self.segments[-1] = Segment(name, last.start_s, t1)
        else:
            self.segments.append(Segment(name, t0, t1))

    def since(self, k: int) -> list[Segment]:
        """The segments recorded from index ``k`` on."""
        return self.segments[k:]


def timed(default: str) -> Callable[[Callable[Concatenate[Any, P], R]], Callable[Concatenate[Any, P], R]]:
    """Decorate a cell primitive: its simulated time goes on the cell's ``timeline`` (the innermost phase a
    skill opened, else ``default``)."""

    def deco(fn: Callable[Concatenate[Any, P], R]) -> Callable[Concatenate[Any, P], R]:
        @functools.wraps(fn)
        def wrapper(self: Any, /, *args: P.args, **kwargs: P.kwargs) -> R:
            with self.timeline.primitive(default, self):
                return fn(self, *args, **kwargs)

        return wrapper

    return deco


def phase_order(names: Iterable[str]) -> list[str]:
    """``names`` in :data:`PHASES` order (others last, alphabetically)."""
    rank = {p: i for i, p in enumerate(PHASES)}
    return sorted(set(names), key=lambda n: (rank.get(n, len(rank)), n))


def phase_totals(segments: Iterable[tuple[str, float, float]]) -> dict[str, float]:
    """Seconds per phase of ``(phase, start, end)`` rows, in :data:`PHASES` order (others last)."""
    out: dict[str, float] = {}
    for name, t0, t1 in segments:
        out[name] = out.get(name, 0.0) + (t1 - t0)
    return {p: out[p] for p in phase_order(out)}
