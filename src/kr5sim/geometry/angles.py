"""Joint-angle bookkeeping: the paper's wrapping (Algorithm 1) and multi-turn equivalents in limits."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
TWO_PI = 2.0 * np.pi
"""2 pi [rad]."""


def wrap_angle(theta: ArrayLike) -> Array:
    """The paper's Algorithm 1: angles [rad] into (-pi, pi] (theta mod 2 pi, then minus 2 pi if > pi).

    Args:
        theta: angles, any shape [rad]

    Returns:
        The angles in (-pi, pi] [rad], same shape.
    """
    t = np.asarray(theta, dtype=np.float64)
    out: Array = t - TWO_PI * np.ceil((t - np.pi) / TWO_PI)
    return out


def equivalent_in_limits(
    theta: ArrayLike, lower: ArrayLike, upper: ArrayLike, reference: ArrayLike | None = None
) -> tuple[Array, NDArray[np.bool_]]:
    """The 2 pi-equivalent of each angle that lies in [lower, upper] and is nearest `reference`.

    A joint such as A4 (-350..350 deg) has two equivalents of most angles inside its range; with a
    previous angle as `reference` the one nearest it is taken, so a path crossing 180 deg never jumps
    by 360 deg. Without a reference the angle is wrapped by Algorithm 1 and, if that is outside the
    range, shifted by one turn (A2 at -180 deg becomes +180 deg). Where no equivalent is inside the
    range, `ok` is False and the angle nearest the reference (or the wrapped one) is returned.

    Args:
        theta: angles [rad]
        lower: lower joint limits, broadcast against `theta` [rad]
        upper: upper joint limits [rad]
        reference: angles to stay nearest (a previous step's) [rad]; None: wrap by Algorithm 1

    Returns:
        (angles [rad], ok) broadcast over the inputs; NaN angles stay NaN with ok False.
    """
    t = np.asarray(theta, dtype=np.float64)
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    # nearest equivalent to the reference; beyond one limit, the only candidate left is one turn back
    if reference is None:
        nearest = wrap_angle(t)
    else:
        ref = np.asarray(reference, dtype=np.float64)
        nearest = t + TWO_PI * np.round((ref - t) / TWO_PI)
    # beyond one limit, the only candidate left is one turn back
    cand = np.where(nearest > hi, nearest - TWO_PI, nearest)
    cand = np.where(cand < lo, cand + TWO_PI, cand)
    ok: NDArray[np.bool_] = (cand >= lo) & (cand <= hi)
    return np.where(ok, cand, nearest), ok
