"""Progress on stderr: a one-line bar for runs that take more than a second (terminals only), and a
sweep's rows (`RowProgress`: a redrawn line on a terminal, a plain line every few seconds otherwise);
the library reports progress through a callback, these are the command line's."""

from __future__ import annotations

import math
import sys
import time
from typing import TypeVar

WIDTH = 30
_Bar = TypeVar("_Bar", bound="ProgressBar")


class ProgressBar:
    """Call it with the fraction done (0..1): it redraws once `delay` seconds have passed;
    `done()` ends its line. Use it as a context manager to end the line on any exit."""

    def __init__(self, label: str, delay: float = 1.0) -> None:
        self.label, self.delay = label, delay
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, fraction: float) -> None:
        if time.perf_counter() - self.start < self.delay or not _terminal():
            return
        fraction = min(max(fraction, 0.0), 1.0)
        filled = int(WIDTH * fraction)
        bar = "#" * filled + "." * (WIDTH - filled)
        self.shown = _write(f"\r{self.label} [{bar}] {fraction * 100:5.1f}%")

    def done(self) -> None:
        if self.shown:
            _write("\n")
            self.shown = False

    def __enter__(self: _Bar) -> _Bar:
        return self

    def __exit__(self, *_: object) -> None:
        self.done()


def _terminal() -> bool:
    """stderr is an open terminal (it may be closed, or None under some launchers)."""
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (ValueError, OSError):
        return False


def _write(text: str) -> bool:
    """Write to stderr; False if it cannot take it."""
    try:
        sys.stderr.write(text)
        sys.stderr.flush()
    except (ValueError, OSError, AttributeError):
        return False
    return True


PLAIN_S = 5.0  # [s] between two plain progress lines (stderr not a terminal)
REDRAW_S = 0.2  # [s] between two redraws of the terminal's line


def duration_text(seconds: float) -> str:
    """[s] as `1h02m`, `3m05s` or `12s`."""
    if not math.isfinite(seconds):
        return "?"
    whole = round(seconds)
    hours, rest = divmod(whole, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m{secs:02d}s" if minutes else f"{secs}s"


class RowProgress(ProgressBar):
    """A sweep's progress on stderr, called with (rows done, rows in all, the row just written):
    on a terminal one line redrawn (after `delay` seconds); otherwise a plain line every `PLAIN_S`
    seconds, both with the rows done of all, the rate of this session's rows and the time left;
    `every_row`: one line per row (its index, status and wall time, the message of a failure).
    `done()` ends the terminal's line."""

    def __init__(self, label: str, every_row: bool = False, delay: float = 1.0) -> None:
        super().__init__(label, delay)
        self.every_row, self.last, self.terminal = every_row, self.start, _terminal()
        self.already: int | None = None  # rows there before the first call (a resumed sweep's)

    def __call__(self, done: int, total: int, row: dict[str, object]) -> None:  # type: ignore[override]
        now = time.perf_counter()
        if self.already is None:
            self.already = done - 1
        if self.every_row:
            self._line(self._row_text(done, total, row))
        elif self.terminal:
            if now - self.start >= self.delay and (now - self.last >= REDRAW_S or done == total):
                self.last = now
                self.shown = _write(f"\r{self.text(done, total, now)}\x1b[K")
        elif now - self.last >= PLAIN_S or (done == total and now - self.start >= PLAIN_S):
            self.last = now
            self._line(self.text(done, total, now))

    def text(self, done: int, total: int, now: float) -> str:
        """`label: 120/8400 rows (1.4 %), 41.3 rows/s, 3m20s left`."""
        rate = (done - (self.already or 0)) / max(now - self.start, 1e-9)
        left = (total - done) / rate if rate > 0 else math.inf
        share = 100.0 * done / total if total else 100.0
        left_text = duration_text(left)
        return f"{self.label}: {done}/{total} rows ({share:.1f} %), {rate:.1f} rows/s, {left_text} left"

    def _row_text(self, done: int, total: int, row: dict[str, object]) -> str:
        wall = row.get("wall_s")
        took = f" {wall * 1e3:.0f} ms" if isinstance(wall, float) and math.isfinite(wall) else ""
        message = f": {row.get('message')}" if row.get("status") != "ok" and row.get("message") else ""
        return f"{self.label}: [{done}/{total}] run {row.get('index')} {row.get('status')}{took}{message}"

    def _line(self, text: str) -> None:
        self.done()
        _write(text + "\n")
