"""A trial's recorder: the frames of a replay, the wrench the skills felt and the thresholds they acted on.

A :class:`Recorder` is a cell's observer (:mod:`jigless.sim.timeline`): after every control step it logs
the F/T sensor's contact wrench (tool frame, the reading the skill sees) with the step and phase, and at
``fps`` frames per simulated second renders the overview camera with the wrist camera inset and the step,
phase and time written on the frame, handing each frame to a sink (a video writer). It reads the
simulation only to draw it; the physics is the same with or without it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import cv2
import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.sim.presentation import add_markers, dress, overview_camera
from jigless.sim.timeline import Segment
from jigless.sim.world import World

Frame = NDArray[np.uint8]
"""An RGB image, height × width × 3."""


class TrialObserver(Protocol):
    """What a trial runner tells a recorder besides the cell's own calls (:class:`~.timeline.Observer`)."""

    def attach(self, world: World, area_xy: tuple[float, float], cell: Any, steps: int = 0) -> None:
        """The trial's world is built and its cell made (``steps``: the assembly's number of steps): start
        watching."""

    def begin_step(self, index: int, part: str) -> None:
        """Assembly step ``index`` (moving ``part``) begins."""

    def on_step(self, cell: Any) -> None: ...

    def annotate(self, name: str, value: float, time_s: float, phase: str) -> None: ...


@dataclass(frozen=True)
class Threshold:
    """A threshold a skill acted on: ``name`` (unit in the name) = ``value`` from ``time_s`` [s], in a
    step and phase."""

    step: int
    name: str
    value: float
    time_s: float
    phase: str


@dataclass
class Trace:
    """The wrench record: per control step time [s], step index, phase, force [N] and torque [N·m] in the
    tool frame (torque about the TCP)."""

    time_s: list[float] = field(default_factory=list)
    step: list[int] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    wrench: list[tuple[float, float, float, float, float, float]] = field(default_factory=list)

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
        """(time (n,), step (n,), wrench (n, 6))."""
        w = np.asarray(self.wrench, dtype=float).reshape(-1, 6)
        return np.asarray(self.time_s, dtype=float), np.asarray(self.step, dtype=np.int64), w


class Recorder:
    """Records a trial for a person: see the module's note.

    Args:
        sink: receives each frame (None: no frames are rendered, only the wrench and thresholds logged).
        fps: frames per simulated second.
        pictures: build the renderers (for :meth:`render`) even without a sink.
        size: the frame's (width, height) [px].
        title: written on every frame (e.g. the run and trial).
    """

    def __init__(
        self,
        sink: Callable[[Frame], None] | None = None,
        fps: float = 8.0,
        size: tuple[int, int] = (640, 360),
        title: str = "",
        pictures: bool = False,
    ) -> None:
        self.sink, self.fps, self.size, self.title = sink, fps, size, title
        self.pictures = pictures or sink is not None
        self.trace = Trace()
        self.thresholds: list[Threshold] = []
        self.frames = 0
        self.last_frame: Frame | None = None
        """The last frame of a film made without a cell (a block episode's)."""
        self.step, self.part, self.steps = -1, "", 0
        self._next_t = 0.0
        self._world: World | None = None
        self._area: tuple[float, float] = (0.0, 0.0)
        self._cell: Any = None
        self._main: mujoco.Renderer | None = None
        self._pip: mujoco.Renderer | None = None
        self._cam: mujoco.MjvCamera | None = None

    # ---- the observer's calls -----------------------------------------------------------------------
    def attach(self, world: World, area_xy: tuple[float, float], cell: Any, steps: int = 0) -> None:
        self._world, self._area, self._cell, self.steps = world, area_xy, cell, steps
        self._next_t = float(world.data.time)
        if self.pictures:
            dress(world)
            w, h = self.size
            self._main = mujoco.Renderer(world.model, h, w)
            self._pip = mujoco.Renderer(world.model, h // 3, (h // 3) * 4 // 3)
            self._cam = overview_camera(world, area_xy)

    @property
    def cell(self) -> Any:
        """The cell watched (None before :meth:`attach`)."""
        return self._cell

    @property
    def segments(self) -> list[Segment]:
        """The watched cell's phases so far."""
        return list(self._cell.timeline.segments) if self._cell is not None else []

    def begin_step(self, index: int, part: str) -> None:
        self.step, self.part = index, part

    def on_step(self, cell: Any) -> None:
        t = float(cell.time)
        w = cell.wrench()
        self.trace.time_s.append(t)
        self.trace.step.append(self.step)
        self.trace.phase.append(cell.timeline.current)
        self.trace.wrench.append((*w.force, *w.torque))
        if self.sink is not None and t + 1e-9 >= self._next_t:
            self.sink(self.render())
            self.frames += 1
            self._next_t += 1.0 / self.fps

    def annotate(self, name: str, value: float, time_s: float, phase: str) -> None:
        self.thresholds.append(Threshold(self.step, name, value, time_s, phase))

    # ---- pictures -----------------------------------------------------------------------------------
    def render(self, caption: str | None = None) -> Frame:
        """The present state: the overview, the wrist camera inset at the top right, and a caption (the
        step, phase and time unless given)."""
        if self._main is None or self._world is None or self._pip is None:
            raise RuntimeError("Recorder.render needs attach() with pictures (or a sink) first")
        d = self._world.data
        self._main.update_scene(d, camera=self._cam)
        add_markers(self._main.scene, self._world, self._area)
        img = np.array(self._main.render())
        self._pip.update_scene(d, camera=self._world.cam_id)
        self._pip.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # (the inset: 4 ms instead of 24)
        add_markers(self._pip.scene, self._world, self._area)
        put_inset(img, self._pip.render(), "wrist camera")
        if caption is None:
            phase = self._cell.timeline.current if self._cell is not None else ""
            step = f"step {self.step + 1}/{self.steps} {self.part}" if self.step >= 0 else "start"
            caption = f"{step} | {phase} | t = {d.time:5.1f} s"
        if self.title:
            _text(img, self.title, (10, 22), 0.55)
        _text(img, caption, (10, img.shape[0] - 12), 0.6)
        return img

    def close(self) -> None:
        for r in (self._main, self._pip):
            if r is not None:
                r.close()
        self._main = self._pip = None


class SceneFilm:
    """Films a MuJoCo model without a :class:`~jigless.sim.cell.Cell` (the block cells of seed 002) from a
    free camera: each :meth:`frame` renders the present state with a caption and an optional inset (the
    tactile images) and hands it to the sink.

    Args:
        model, data: what to film.
        sink: receives each frame.
        lookat: the camera's target (world) [m]; distance [m], azimuth and elevation [deg].
        size: (width, height) [px]; title: written on every frame.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        sink: Callable[[Frame], None],
        lookat: NDArray[np.float64],
        distance: float = 0.4,
        azimuth: float = 45.0,
        elevation: float = -25.0,
        size: tuple[int, int] = (640, 360),
        title: str = "",
    ) -> None:
        self.data, self.sink, self.title = data, sink, title
        self.frames = 0
        self._r = mujoco.Renderer(model, size[1], size[0])
        self._cam = mujoco.MjvCamera()
        self._cam.lookat[:] = lookat
        self._cam.distance, self._cam.azimuth, self._cam.elevation = distance, azimuth, elevation

    def frame(self, caption: str, inset: Frame | None = None, label: str = "", emit: bool = True) -> Frame:
        """Render the present state (and hand it to the sink unless ``emit`` is False)."""
        self._r.update_scene(self.data, camera=self._cam)
        img = np.array(self._r.render())
        if inset is not None:
            put_inset(img, inset, label)
        if self.title:
            _text(img, self.title, (10, 22), 0.55)
        _text(img, caption, (10, img.shape[0] - 12), 0.6)
        if emit:
            self.sink(img)
            self.frames += 1
        return img

    def close(self) -> None:
        self._r.close()


def png(frame: Frame) -> bytes:
    """A frame as PNG bytes."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("OpenCV could not encode a frame as PNG")
    return bytes(buf.tobytes())


def put_inset(img: Frame, inset: Frame, label: str) -> None:
    """Draw ``inset`` in a white frame at the top right of ``img``, ``label`` at its bottom left."""
    h, w = inset.shape[:2]
    x0, y0 = img.shape[1] - w - 8, 8
    img[y0 - 2 : y0 + h + 2, x0 - 2 : x0 + w + 2] = 255
    img[y0 : y0 + h, x0 : x0 + w] = inset
    if label:
        _text(img, label, (x0 + 4, y0 + h - 6), 0.4)


def _text(img: Frame, s: str, org: tuple[int, int], scale: float) -> None:
    """``s`` in white on a darkened band (readable on any background); ``org``: its baseline's start."""
    (w, h), base = cv2.getTextSize(s, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x0, y0 = max(org[0] - 4, 0), max(org[1] - h - 4, 0)
    x1, y1 = min(org[0] + w + 4, img.shape[1]), min(org[1] + base + 2, img.shape[0])
    img[y0:y1, x0:x1] = (img[y0:y1, x0:x1] * 0.35).astype(np.uint8)
    cv2.putText(img, s, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
