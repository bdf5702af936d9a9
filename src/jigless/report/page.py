"""One self-contained HTML page: sections with a table of contents, inlined images and videos.

Everything a report shows is inlined as ``data:`` URIs (PNG images, MP4 replays), so the file opens from
disk in any browser, without a server, and can be mailed as it is. No script runs on the page.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

STYLE = (
    "body{font-family:system-ui,sans-serif;max-width:1080px;margin:2em auto;padding:0 1em;color:#222}"
    "td,th{padding:2px 10px;text-align:left}table{border-collapse:collapse;margin:.5em 0}"
    "tr:nth-child(even){background:#f3f3f3}img,video{max-width:100%}"
    "nav a{margin-right:1em}.bad{color:#cc3311}.ok{color:#228833}"
    ".card{border:1px solid #ddd;border-radius:6px;padding:.6em 1em;margin:1em 0}"
    ".row{display:flex;gap:1em;flex-wrap:wrap}.row>*{flex:1 1 420px}"
    "pre{background:#f6f6f6;padding:.8em;overflow-x:auto;font-size:85%}"
)


def png_of(fig: Any, dpi: int = 110) -> bytes:
    """A matplotlib figure as PNG bytes (the figure is closed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def esc(s: object) -> str:
    return html.escape(str(s))


class Page:
    """An HTML page built section by section."""

    def __init__(self, title: str) -> None:
        self.title = title
        self._body: list[str] = []
        self._toc: list[tuple[str, str]] = []

    def section(self, anchor: str, title: str, level: int = 2) -> None:
        """Start a section (listed in the page's contents when ``level`` is 2)."""
        if level == 2:
            self._toc.append((anchor, title))
        self._body.append(f"<h{level} id='{esc(anchor)}'>{esc(title)}</h{level}>")

    def text(self, s: str) -> None:
        """A paragraph of plain text (escaped)."""
        self._body.append(f"<p>{esc(s)}</p>")

    def raw(self, s: str) -> None:
        """HTML as it is (the caller escapes what it interpolates)."""
        self._body.append(s)

    def table(
        self, header: list[str], rows: Sequence[Sequence[object]], cls: list[str | None] | None = None
    ) -> None:
        """A table; ``cls``: per row a CSS class (``ok``, ``bad``) or None."""
        out = ["<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>"]
        for i, r in enumerate(rows):
            c = cls[i] if cls is not None else None
            attr = f" class='{c}'" if c else ""
            out.append(f"<tr{attr}>" + "".join(f"<td>{esc(v)}</td>" for v in r) + "</tr>")
        self._body.append("".join(out) + "</table>")

    def image(self, png: bytes, alt: str, width: int | None = None) -> None:
        self._body.append(image_tag(png, alt, width))

    def figure(self, fig: Any, alt: str) -> None:
        """A matplotlib figure, inlined."""
        self.image(png_of(fig), alt)

    def video(self, path: Path, alt: str, anchor: str | None = None, poster: bytes | None = None) -> None:
        self._body.append(video_tag(path, alt, anchor, poster))

    def html(self) -> str:
        nav = "".join(f"<a href='#{esc(a)}'>{esc(t)}</a>" for a, t in self._toc)
        return "\n".join(
            [
                "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
                f"<title>{esc(self.title)}</title><style>{STYLE}</style></head><body>",
                f"<h1>{esc(self.title)}</h1><nav>{nav}</nav>",
                *self._body,
                "</body></html>",
            ]
        )

    def write(self, path: Path) -> Path:
        """Write the page atomically (a killed write leaves the old report)."""
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(self.html(), encoding="utf-8")
        tmp.replace(path)
        return path


def image_tag(png: bytes, alt: str, width: int | None = None) -> str:
    w = f" width='{width}'" if width else ""
    return f"<img alt='{esc(alt)}'{w} src='data:image/png;base64,{base64.b64encode(png).decode()}'>"


def video_tag(path: Path, alt: str, anchor: str | None = None, poster: bytes | None = None) -> str:
    """An inlined MP4 (or GIF, as an image) captioned with ``alt`` and its file's name; ``poster``: a PNG
    shown before it plays."""
    data = base64.b64encode(path.read_bytes()).decode()
    ident = f" id='{esc(anchor)}'" if anchor else ""
    if path.suffix.lower() == ".gif":
        body = f"<img alt='{esc(alt)}' src='data:image/gif;base64,{data}'>"
    else:
        still = f" poster='data:image/png;base64,{base64.b64encode(poster).decode()}'" if poster else ""
        body = (
            f"<video controls muted loop preload='metadata'{still} aria-label='{esc(alt)}' "
            f"src='data:video/mp4;base64,{data}'></video>"
        )
    return (
        f"<figure{ident}>{body}<figcaption>{esc(alt)} (<code>{esc(path.name)}</code>)</figcaption></figure>"
    )
