"""A report opened in a real headless browser (Chromium, from Debian's ``chromium`` package): load it from
disk, collect console messages and failed loads, ask the page what it shows, take screenshots.

Chromium is driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``: JSON messages ending
in NUL on file descriptors 3 and 4), so nothing but the standard library is needed and no port is opened.
Used by the report's browser test and to make the screenshots in ``docs/``:

    python -m jigless.report.browser runs/demo/report.html docs/img/report
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from jigless.errors import JiglessError

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--mute-audio",
    "--remote-debugging-pipe",
)
"""Headless, offline (no background connections: the machine's network is closed), no sandbox (root)."""
CHECK_JS = """(() => {
  const imgs = [...document.images];
  const vids = [...document.querySelectorAll('video')];
  return JSON.stringify({
    title: document.title,
    sections: [...document.querySelectorAll('h2')].map(h => h.id),
    images: imgs.length,
    broken_images: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length,
    videos: vids.length,
    video_errors: vids.filter(v => v.error !== null).length,
    videos_with_metadata: vids.filter(v => v.readyState >= 1).length,
    h264: document.createElement('video').canPlayType('video/mp4; codecs="avc1.42E01E"'),
    height: document.documentElement.scrollHeight,
  });
})()"""


class BrowserError(JiglessError):
    """Chromium is missing, failed to start or did not answer."""


def chromium() -> str | None:
    """The Chromium executable (``$JIGLESS_CHROMIUM``, else ``chromium`` or ``chromium-browser`` on the
    path), or None."""
    env = os.environ.get("JIGLESS_CHROMIUM")
    if env:
        return env
    return shutil.which("chromium") or shutil.which("chromium-browser")


@dataclass
class PageCheck:
    """What a loaded page showed: console messages, failed loads, and :data:`CHECK_JS`'s answer."""

    console: list[str] = field(default_factory=list)
    failed_loads: list[str] = field(default_factory=list)
    facts: dict[str, Any] = field(default_factory=dict)


class Browser:
    """One headless Chromium, driven over the DevTools pipe (use as a context manager)."""

    def __init__(self, width: int = 1200, height: int = 900, timeout_s: float = 60.0) -> None:
        exe = chromium()
        if exe is None:
            raise BrowserError("no Chromium found (Debian: apt-get install chromium)")
        self.timeout_s = timeout_s
        self._profile = tempfile.mkdtemp(prefix="jigless-chromium-")
        r_cmd, w_cmd = os.pipe()  # we write commands, Chromium reads fd 3
        r_out, w_out = os.pipe()  # Chromium writes fd 4, we read
        args = [
            exe,
            *FLAGS,
            f"--user-data-dir={self._profile}",
            f"--window-size={width},{height}",
            "about:blank",
        ]

        def fds() -> None:
            os.dup2(r_cmd, 3)
            os.dup2(w_out, 4)

        self._proc = subprocess.Popen(
            args, preexec_fn=fds, pass_fds=(3, 4), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        os.close(r_cmd)
        os.close(w_out)
        self._w, self._r = w_cmd, r_out
        self._buf = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self._session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(f"{domain}.enable", session=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # ---- the protocol -------------------------------------------------------------------------------
    def _read(self) -> dict[str, Any]:
        deadline = time.monotonic() + self.timeout_s
        while b"\0" not in self._buf:
            if time.monotonic() > deadline or self._proc.poll() is not None:
                raise BrowserError("Chromium stopped answering")
            chunk = os.read(self._r, 1 << 20)
            if not chunk:
                raise BrowserError("Chromium closed its DevTools pipe")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        out: dict[str, Any] = json.loads(msg)
        return out

    def call(
        self, method: str, params: dict[str, Any] | None = None, session: bool = False
    ) -> dict[str, Any]:
        """Send one DevTools command and wait for its answer (events that arrive meanwhile are kept)."""
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = self._session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        while True:
            m = self._read()
            if m.get("id") == self._id:
                if "error" in m:
                    raise BrowserError(f"{method}: {m['error'].get('message')}")
                result: dict[str, Any] = m.get("result", {})
                return result
            self.events.append(m)

    def wait_for(self, event: str) -> dict[str, Any]:
        for i, m in enumerate(self.events):
            if m.get("method") == event:
                return self.events.pop(i)
        while True:
            m = self._read()
            if m.get("method") == event:
                return m
            self.events.append(m)

    # ---- what the tests and the docs use ------------------------------------------------------------
    def open(self, path: Path, settle_s: float = 1.0) -> PageCheck:
        """Load ``path`` from disk, wait for its load event and ``settle_s`` [s], and check it."""
        self.events.clear()
        self.call("Page.navigate", {"url": path.resolve().as_uri()}, session=True)
        self.wait_for("Page.loadEventFired")
        time.sleep(settle_s)
        facts = json.loads(self.evaluate(CHECK_JS))
        check = PageCheck(facts=facts)
        self.call("Runtime.evaluate", {"expression": "0"}, session=True)  # flush queued events
        for m in self.events:
            p = m.get("params", {})
            if m.get("method") == "Runtime.consoleAPICalled":
                check.console.append(f"{p.get('type')}: {[a.get('value') for a in p.get('args', [])]}")
            elif m.get("method") == "Runtime.exceptionThrown":
                check.console.append(f"exception: {p.get('exceptionDetails', {}).get('text')}")
            elif m.get("method") == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                check.console.append(f"log: {p['entry'].get('text')}")
            elif m.get("method") == "Network.loadingFailed":
                check.failed_loads.append(str(p.get("errorText")))
        return check

    def evaluate(self, js: str) -> Any:
        r = self.call("Runtime.evaluate", {"expression": js, "returnByValue": True}, session=True)
        return r.get("result", {}).get("value")

    def screenshot(self, out: Path, y: float = 0.0, height: float | None = None, width: float = 1200) -> Path:
        """A PNG of the loaded page from ``y`` [CSS px] down, ``height`` px tall (None: to the end)."""
        total = float(self.evaluate("document.documentElement.scrollHeight"))
        h = total - y if height is None else min(height, total - y)
        clip = {"x": 0, "y": y, "width": width, "height": max(h, 1.0), "scale": 1}
        r = self.call(
            "Page.captureScreenshot",
            {"format": "png", "clip": clip, "captureBeyondViewport": True},
            session=True,
        )
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(base64.b64decode(r["data"]))
        return out

    def close(self) -> None:
        try:
            os.write(self._w, json.dumps({"id": -1, "method": "Browser.close"}).encode() + b"\0")
            self._proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self._proc.kill()
        for fd in (self._w, self._r):
            with contextlib.suppress(OSError):
                os.close(fd)
        shutil.rmtree(self._profile, ignore_errors=True)


def section_top(b: Browser, anchor: str) -> float:
    """The page offset [CSS px] of the element with id ``anchor``."""
    find = f"document.getElementById({json.dumps(anchor)})"
    js = f"(() => {{ const e = {find}; return e ? e.offsetTop : -1 }})()"
    return float(b.evaluate(js))


def main(argv: list[str]) -> int:
    """``python -m jigless.report.browser REPORT.html OUT_DIR``: screenshots of a report's sections."""
    if len(argv) != 2:
        sys.stderr.write("usage: python -m jigless.report.browser REPORT.html OUT_DIR\n")
        return 2
    report, out_dir = Path(argv[0]), Path(argv[1])
    with Browser() as b:
        check = b.open(report)
        if check.console or check.failed_loads:
            sys.stderr.write(f"the page reported problems: {check.console + check.failed_loads}\n")
            return 1
        for anchor in check.facts.get("sections", []):
            top = section_top(b, anchor)
            if top >= 0:
                b.screenshot(out_dir / f"{anchor}.png", max(top - 10, 0), 900)
                sys.stdout.write(f"{out_dir / (anchor + '.png')}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
