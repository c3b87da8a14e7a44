"""A one-line progress bar on stderr for runs that take more than a second (terminals only); the
library reports progress through a callback, this is the command line's."""

from __future__ import annotations

import sys
import time

WIDTH = 30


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

    def __enter__(self) -> ProgressBar:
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
