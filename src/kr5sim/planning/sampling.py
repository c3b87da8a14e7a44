"""Sampling a path: the paper's N equal steps, or the ticks of a control clock.

`sample(path, steps=N)` gives N + 1 samples at equal distances, timed by the path's profile;
`sample(path, rate=HZ)` gives samples at t = k / HZ while t < duration, then one at the end itself
(so the last interval may be shorter: the path ends between two ticks of the control clock).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance, real, whole
from kr5sim.errors import InputError
from kr5sim.planning.path import CartesianPath

Array = NDArray[np.float64]

MAX_SAMPLES = 1_000_000  # more samples than this is a mistake (a 1 kHz clock for 16 minutes)
BLOCK = 4096  # samples per block of sampling, planning and the plan's diagnostics (a few MB of work arrays)


@dataclass(frozen=True)
class Samples:
    """Path samples: what the planners follow.

    Attributes:
        t: (N,) time [s].
        s: (N,) distance along the path [m].
        pose: (N, 4, 4) desired poses [m].
        velocity: (N, 6) desired twist [angular rad/s; linear m/s] in the base frame (Jacobian rows).
        segment: (N,) index of the path segment each sample lies on.
        path: the path sampled (the simulation follows it between samples).
        rate: [Hz] the control rate of `sample(path, rate=...)`; None for equal steps.
    """

    t: Array
    s: Array
    pose: Array
    velocity: Array
    segment: NDArray[np.int_]
    path: CartesianPath | None = None
    rate: float | None = None

    def __len__(self) -> int:
        return len(self.t)

    @property
    def steps(self) -> int:
        """Number of steps between samples (N - 1)."""
        return len(self.t) - 1


def sample(path: CartesianPath, steps: int | None = None, rate: float | None = None) -> Samples:
    """Sample `path` in `steps` equal steps of distance, or in time at `rate` [Hz]; give exactly one.

    Steps: N + 1 samples at s = k L / N, timed by the path's profile. Rate: samples at t = k / rate
    while t < duration, then the end (so the last interval may be shorter).

    Args:
        path: the path to sample
        steps: the number of equal steps of distance
        rate: the sampling rate in time [Hz]

    Raises:
        InputError: both or neither of `steps` and `rate`, or more than `MAX_SAMPLES` samples.
    """
    instance(path, CartesianPath, "path", "a line, circle or load_path()")
    if (steps is None) == (rate is None):
        raise InputError("give either steps (equal steps along the path) or rate (samples per second)")
    if steps is not None:
        steps = whole(steps, "steps")
        _check_count(steps + 1, f"{steps:,} steps" if steps < 1e18 else "so many steps", "steps")
        s = path.length * np.arange(steps + 1) / steps
        t = np.empty(len(s))
    else:
        assert rate is not None
        rate = real(rate, "rate", positive=True)
        ticks = path.duration * rate  # may overflow to inf: refused below, before any int()
        _check_count(ticks + 1, f"{rate:g} Hz over {path.duration:.4g} s", "rate")
        count = max(1, int(np.ceil(ticks - 1e-9)))  # at least the start and the end
        t = np.append(np.arange(count) / rate, path.duration)
        s = np.empty(len(t))
    n = len(t)
    poses, velocity, seg = np.empty((n, 4, 4)), np.empty((n, 6)), np.empty(n, dtype=np.int_)
    for part in blocks(n):  # sample by sample: blocks keep the work arrays small
        if steps is not None:
            t[part] = path.time_at(s[part])
            _, speed = path.timing(t[part])
        else:
            s[part], speed = path.timing(t[part])
        poses[part], tangent, angular, seg[part] = path.evaluate(s[part])
        velocity[part] = np.concatenate([angular, tangent], axis=-1) * speed[:, None]
    return Samples(
        t=t,
        s=s,
        pose=poses,
        velocity=velocity,
        segment=seg,
        path=path,
        rate=None if rate is None else float(rate),
    )


def blocks(n: int) -> list[slice]:
    """Slices of `BLOCK` samples covering 0..n, the last with at least two samples where n > 1 (one
    pose alone goes through `KR5.ik`'s plain-float solver, which may differ in the last bits)."""
    starts = list(range(0, n, BLOCK))
    if len(starts) > 1 and n - starts[-1] == 1:
        starts.pop()
    return [slice(a, b) for a, b in zip(starts, [*starts[1:], n], strict=True)]


def _check_count(count: float, what: str, arg: str) -> None:
    if not count <= MAX_SAMPLES:
        shown = f"{count:,.0f}" if count < 1e18 else "more than 1e18"  # also inf
        fix = "fewer steps" if arg == "steps" else "a lower rate, or a shorter duration (a higher speed)"
        raise InputError(f"{what} makes {shown} samples, more than {MAX_SAMPLES:,}: give {fix}", arg=arg)
