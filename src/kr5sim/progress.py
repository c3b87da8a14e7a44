"""A one-line progress bar on stderr, for runs that take more than a second (terminals only)."""

from __future__ import annotations

import sys
import time

WIDTH = 30


class Progress:
    """`update(done)` redraws the bar once `delay` seconds have passed; `done()` ends its line."""

    def __init__(self, label: str, total: float, delay: float = 1.0) -> None:
        self.label, self.total, self.delay = label, max(float(total), 1e-12), delay
        self.start = time.perf_counter()
        self.shown = False

    def update(self, done: float) -> None:
        if time.perf_counter() - self.start < self.delay or not sys.stderr.isatty():
            return
        fraction = min(max(done / self.total, 0.0), 1.0)
        filled = int(WIDTH * fraction)
        bar = "#" * filled + "." * (WIDTH - filled)
        print(f"\r{self.label} [{bar}] {fraction * 100:5.1f}%", end="", file=sys.stderr, flush=True)
        self.shown = True

    def done(self) -> None:
        if self.shown:
            print(file=sys.stderr)
