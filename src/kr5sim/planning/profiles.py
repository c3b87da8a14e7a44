"""Velocity profiles along a segment: all the timing maths of a path, in one place.

Per segment of length L [m], with speed v [m/s] and, for the trapezoid, acceleration a [m/s^2]:

- constant (a is None): the paper's constant Cartesian speed, s(tau) = v tau, duration L / v;
- trapezoid: from rest to rest, accelerating at a up to the peak speed v_p = min(v, sqrt(L a)) (a
  triangle when the segment is too short to reach v), cruising, then braking at a. Duration
  T = v_p / a + L / v_p; the ramps take v_p / a each and cover v_p^2 / (2 a) each.

Every function works elementwise on arrays (one entry per sample, with its segment's numbers).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import real
from kr5sim.errors import InputError

Array = NDArray[np.float64]


def peak_speed(length: Array, speed: Array, accel: Array) -> Array:
    """The trapezoid's top speed [m/s]: `speed`, or less on a segment too short to reach it."""
    out: Array = np.minimum(speed, np.sqrt(length * accel))
    return out


def durations(length: Array, speed: Array, accel: Array | None) -> Array:
    """Time to travel each segment [s]."""
    if accel is None:
        out: Array = length / speed
        return out
    peak = peak_speed(length, speed, accel)
    return peak / accel + length / peak


def distance_at(tau: Array, length: Array, speed: Array, accel: Array | None) -> tuple[Array, Array]:
    """Distance s [m] and speed ds/dt [m/s] at time tau [s] into the segment (0 <= tau <= duration)."""
    if accel is None:
        return speed * tau, np.array(speed, dtype=np.float64, copy=True)
    peak = peak_speed(length, speed, accel)
    ramp = peak / accel
    total = ramp + length / peak
    tau = np.minimum(tau, total)
    rest = total - tau
    s = np.where(
        tau < ramp,
        0.5 * accel * tau**2,
        np.where(rest < ramp, length - 0.5 * accel * rest**2, 0.5 * accel * ramp**2 + peak * (tau - ramp)),
    )
    ds = np.where(tau < ramp, accel * tau, np.where(rest < ramp, accel * rest, peak))
    return s, ds


def time_at(sigma: Array, length: Array, speed: Array, accel: Array | None) -> Array:
    """Inverse of `distance_at`: the time [s] into the segment at which it has covered sigma [m]."""
    if accel is None:
        out: Array = sigma / speed
        return out
    peak = peak_speed(length, speed, accel)
    ramp_len = 0.5 * peak**2 / accel
    total = peak / accel + length / peak
    out = np.where(
        sigma < ramp_len,
        np.sqrt(2.0 * sigma / accel),
        np.where(
            sigma > length - ramp_len,
            total - np.sqrt(np.maximum(2.0 * (length - sigma) / accel, 0.0)),
            peak / accel + (sigma - ramp_len) / peak,
        ),
    )
    return out


def speed_for_duration(total_length: float, accel: Array | None, duration: float) -> float:
    """The one speed [m/s] that makes a path of `total_length` [m] take `duration` [s].

    Constant: v = L / T. Trapezoids that all reach v: T = L / v + v sum(1 / a_i), whose smaller root
    is taken; a duration below 2 sqrt(L sum(1 / a_i)) cannot be reached (InputError).
    """
    duration = real(duration, "duration", positive=True)
    if accel is None:
        return total_length / duration
    inv_a = float(np.sum(1.0 / accel))
    ratio = 4.0 * total_length * inv_a / duration / duration  # disc / T^2, without overflowing T^2
    if ratio > 1.0:
        shortest = 2.0 * math.sqrt(total_length * inv_a)
        raise InputError(
            f"duration {duration:g} s is too short for the path's acceleration: at least {shortest:.3f} s",
            arg="duration",
        )
    # the smaller root of v^2 sum(1/a) - T v + L = 0, written without the cancellation of T - sqrt(disc)
    return 2.0 * total_length / (duration * (1.0 + math.sqrt(1.0 - ratio)))
