"""Self-contained HTML pages for reports: inline CSS, no scripts and nothing fetched from elsewhere.

A `Page` is a title and a list of blocks, added in order; `render()` gives the document as a string and
`write(target)` writes it atomically. All text is escaped; images and videos are linked by relative
URLs (files beside the page, e.g. "figure5.png"), so the page and its files can be moved together:

    page = Page("Comparison")
    page.heading("Errors").table(["planner", "max [mm]"], [["analytic", "0.00"], ["jacobian", "6.49"]])
    page.image("errors.png", "error versus time", *png_size(folder / "errors.png"))
    page.video("compare.mp4", 640, 360, caption="analytic left, jacobian right")
    page.write(folder / "report.html")

Table cells that read as numbers ("6.49", "-1.2e-13", "12x", "3%", "-") are right-aligned, and so are
the headers of columns of numbers.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Sequence
from html import escape
from pathlib import Path, PurePosixPath
from urllib.parse import quote, urlsplit

from kr5sim.errors import InputError
from kr5sim.files import write_text

NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?\s*(x|%)?$|^-$")

STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; color: #1b1b1b; background: #fff; margin: 2em auto;
  max-width: 72em; padding: 0 1.5em; }
h1, h2, h3 { line-height: 1.2; }
table { border-collapse: collapse; margin: 0.8em 0 1.4em; }
caption { text-align: left; font-weight: 600; padding-bottom: 0.3em; }
th, td { border-bottom: 1px solid #ccc; padding: 0.25em 0.7em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
figure { margin: 1em 0 1.6em; }
figcaption { color: #444; font-size: 0.93em; margin-top: 0.3em; }
img, video { max-width: 100%; height: auto; background: #eee; }
pre { background: #f6f6f6; padding: 0.8em 1em; overflow-x: auto; font-size: 0.9em; }
"""


def relative_url(src: str) -> str:
    """`src` (a path relative to the page, "/"-separated) as an escaped URL; InputError for an absolute
    path, a URL with a scheme or host, or a path that climbs out of the page's folder."""
    if not isinstance(src, str) or not src.strip():
        raise InputError("give a file name relative to the page, e.g. figure.png", arg="src", value=src)
    parts = urlsplit(src)
    path = PurePosixPath(src)
    if parts.scheme or parts.netloc or path.is_absolute() or "\\" in src or ".." in path.parts:
        raise InputError(
            "must be a path relative to the page's folder (a file beside it, or below it), not an"
            " absolute path or a URL: the page links only files that travel with it",
            arg="src",
            value=src,
        )
    return quote(src)


def _size(width: int | None, height: int | None) -> str:
    """width and height attributes [px]; InputError unless they are positive integers (or None)."""
    out = ""
    for name, value in (("width", width), ("height", height)):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise InputError("must be a positive whole number of pixels", arg=name, value=value)
        out += f' {name}="{value}"'
    return out


def png_size(path: str | Path) -> tuple[int, int]:
    """(width, height) [px] of a PNG file, read from its header; InputError if it is not a PNG."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise InputError("is not a PNG file", arg="path", value=str(path))
    width, height = struct.unpack(">II", head[16:24])
    return int(width), int(height)


def is_number(text: object) -> bool:
    """Whether a table cell reads as a number ("6.49", "-1.2e-13", "12x", "3%"; "-" for none)."""
    return NUMBER.match(str(text).strip()) is not None


def _cell(tag: str, text: object, number: bool) -> str:
    css = ' class="num"' if number else ""
    return f"<{tag}{css}>{escape(str(text))}</{tag}>"


class Page:
    """An HTML page built block by block; every adder returns the page, so calls chain."""

    def __init__(self, title: str, lang: str = "en") -> None:
        self.title = str(title)
        self.lang = str(lang)
        self.blocks: list[str] = []

    def heading(self, text: str, level: int = 2) -> Page:
        """A heading, <h1> to <h6> (the page's title is not added by itself: give it as level 1)."""
        if isinstance(level, bool) or level not in range(1, 7):
            raise InputError("must be 1 to 6", arg="level", value=level)
        self.blocks.append(f"<h{level}>{escape(str(text))}</h{level}>")
        return self

    def text(self, text: str) -> Page:
        """A paragraph of plain text."""
        self.blocks.append(f"<p>{escape(str(text))}</p>")
        return self

    def bullets(self, items: Sequence[str]) -> Page:
        """A bulleted list of plain-text items."""
        lines = "".join(f"<li>{escape(str(item))}</li>" for item in items)
        self.blocks.append(f"<ul>{lines}</ul>")
        return self

    def table(self, header: Sequence[object], rows: Sequence[Sequence[object]], caption: str = "") -> Page:
        """A table: a header row and rows of cells (any values, shown as str); every row as long as
        the header. Cells that read as numbers are right-aligned (`is_number`), and so are the headers of
        columns of numbers."""
        width = len(header)
        for k, row in enumerate(rows):
            if len(row) != width:
                raise InputError(f"row {k} has {len(row)} cells, the header {width}", arg="rows")
        parts = ["<table>"]
        if caption:
            parts.append(f"<caption>{escape(str(caption))}</caption>")
        numeric = [bool(rows) and all(is_number(row[k]) for row in rows) for k in range(width)]
        head = "".join(_cell("th", h, numeric[k]) for k, h in enumerate(header))
        parts += [f"<thead><tr>{head}</tr></thead>", "<tbody>"]
        parts += ["<tr>" + "".join(_cell("td", c, is_number(c)) for c in row) + "</tr>" for row in rows]
        parts.append("</tbody></table>")
        self.blocks.append("\n".join(parts))
        return self

    def image(
        self, src: str, alt: str, width: int | None = None, height: int | None = None, caption: str = ""
    ) -> Page:
        """An image file at `src` (relative to the page) with its alt text and size [px] (see `png_size`;
        given, the page keeps its layout while the image loads)."""
        tag = f'<img src="{escape(relative_url(src))}" alt="{escape(str(alt))}"{_size(width, height)}>'
        return self._figure(tag, caption)

    def video(self, src: str, width: int | None = None, height: int | None = None, caption: str = "") -> Page:
        """An MP4 video at `src` (relative to the page), with controls, muted and looping, played
        inline; only its metadata is loaded until it is played. Browsers that cannot play it show a
        link to the file."""
        url = escape(relative_url(src))
        tag = (
            f'<video controls muted loop playsinline preload="metadata"{_size(width, height)}>'
            f'<source src="{url}" type="video/mp4">'
            f'<a href="{url}">{escape(src)}</a></video>'
        )
        return self._figure(tag, caption)

    def code(self, text: str) -> Page:
        """Preformatted text (a terminal table, a command line) in a <pre><code> block."""
        self.blocks.append(f"<pre><code>{escape(str(text))}</code></pre>")
        return self

    def _figure(self, tag: str, caption: str) -> Page:
        text = f"<figcaption>{escape(str(caption))}</figcaption>" if caption else ""
        self.blocks.append(f"<figure>{tag}{text}</figure>")
        return self

    def render(self) -> str:
        """The whole document (HTML5, UTF-8)."""
        body = "\n".join(self.blocks)
        return (
            f'<!DOCTYPE html>\n<html lang="{escape(self.lang)}">\n<head>\n<meta charset="utf-8">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{escape(self.title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
            f"{body}\n</body>\n</html>\n"
        )

    def write(self, target: str | Path) -> Path:
        """Write the page to `target` atomically (a temporary file renamed into place); returns it."""
        return write_text(target, self.render())
