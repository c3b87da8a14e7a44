"""Feasible timing of a Cartesian path: the same geometry, re-timed time-optimally (TOPP-RA) so that
no joint exceeds its speed or acceleration limit, from rest to rest (`--timing feasible`).

The joint path q(s) of each segment comes from the closed-form IK on one branch (as the analytic
planner), sampled densely enough that a cubic spline through it is within `SPLINE_TOL` of the IK
between the samples. toppra then finds the fastest path speed sd(s) on a grid under the limits; the
times follow from dt = 2 ds / (sd_i + sd_(i+1)) (constant path acceleration between grid points, which
the Schedule's cubic Hermite pieces reproduce exactly). Every segment starts and ends at rest, as a
LIN/CIRC move does: a corner between segments can only be passed at rest.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import instance, whole
from kr5sim.errors import InputError, PlanningError
from kr5sim.kinematics import KR5, check_criterion
from kr5sim.planning.path import CartesianPath, Schedule
from kr5sim.planning.ptp import MAX_ACCEL, axis_limits

Array = NDArray[np.float64]

DEFAULT_MAX_ACCEL = MAX_ACCEL  # [rad/s^2] the KR5's, derived from its drives (kr5sim.planning.ptp)

SPLINE_TOL = 1e-6  # [rad] a joint spline's largest error against the IK between its samples
UNLIMITED = 1e6  # [m/s^2] the "acceleration" of a constant-speed profile's step, for toppra
HEADROOM = 1e-3  # toppra is given the limits this share lower: sampled between its grid points, and
# differenced between control ticks, the timing then never reads above them (it overshoots by ~1e-5)
SAMPLE_STEP = 1e-3  # [m] the first sampling's spacing (finer where the spline needs it)
MAX_SAMPLES = 400_000  # more IK samples than this: the joint path does not converge (a jump)
GRIDPOINTS = 2000  # toppra's grid intervals over the whole path, by default
MIN_GRID = 50  # toppra's grid intervals on the shortest segment, at least
REPORT_STEP = 1e-3  # [s] the sampling of `timing_report`

logging.getLogger("toppra").addHandler(logging.NullHandler())  # the library never prints


@dataclass(frozen=True)
class JointPath:
    """The IK along a path, one entry per segment: local distances s [m] (from 0 to the segment's
    length) and joint values q (n, 6) [rad]; `spline_error` [rad] is the largest measured error of the
    splines through every other sample at the samples between them."""

    s: tuple[Array, ...]
    q: tuple[Array, ...]
    spline_error: float


def feasible(
    path: CartesianPath,
    robot: KR5,
    q_start: ArrayLike | None = None,
    criterion: str = "all",
    max_speed: ArrayLike | None = None,
    max_accel: ArrayLike | None = None,
    gridpoints: int | None = None,
    within_request: bool = True,
) -> CartesianPath:
    """`path` re-timed time-optimally within the joint limits, at rest at each segment's ends.

    Args:
        q_start, criterion: the IK branch, as the analytic planner (`KR5.follow`).
        max_speed: joint speed limits (6,) or one number [rad/s]; default the KR5's `max_speed`.
        max_accel: joint acceleration limits (6,) or one number [rad/s^2]; default `DEFAULT_MAX_ACCEL`.
        gridpoints: toppra's grid intervals over the whole path (default `GRIDPOINTS`).
        within_request: the path's own speed and acceleration [m/s, m/s^2] are limits too (never
            faster than asked, slower where a joint needs it); False: as fast as the joints allow.
    Returns:
        the same segments with a `Schedule`.
    Raises:
        UnreachableError: the IK fails along the path. PlanningError: no timing exists.
    """
    instance(path, CartesianPath, "path", "a line, circle or load_path()")
    instance(robot, KR5, "robot")
    check_criterion(criterion)
    if path.timed.any():
        raise InputError("feasible timing applies to lines and circles only: this path has PTP moves")
    speed = axis_limits(max_speed, robot.max_speed, "max_speed")
    accel = axis_limits(max_accel, DEFAULT_MAX_ACCEL, "max_accel")
    total = GRIDPOINTS if gridpoints is None else whole(gridpoints, "gridpoints", minimum=10)
    joints = joint_path(path, robot, q_start, criterion)
    offsets = np.concatenate([[0.0], np.cumsum(path.lengths)])
    t_all, s_all, sd_all = [np.zeros(1)], [np.zeros(1)], [np.zeros(1)]
    for k, (s, q) in enumerate(zip(joints.s, joints.q, strict=True)):
        count = max(MIN_GRID, round(total * s[-1] / path.length))
        grid = np.linspace(0.0, s[-1], count + 1)
        v_max, a_max = speed, accel
        if within_request:  # the path's own speed and acceleration as limits on s, a seventh coordinate
            q = np.column_stack([q, s])
            asked = path.accels[k] if path.accels is not None else UNLIMITED
            v_max, a_max = np.append(speed, path.speeds[k]), np.append(accel, asked)
        sd = parameterize(s, q, grid, v_max * (1 - HEADROOM), a_max * (1 - HEADROOM), offsets[k])
        t = integrate_time(grid, sd, offsets[k])
        t_all.append(t_all[-1][-1] + t[1:])
        s_all.append(offsets[k] + grid[1:])
        sd_all.append(sd[1:])
    s_cat = np.concatenate(s_all)
    s_cat[-1] = path.length  # the sum of the segments' lengths, to the last bit
    schedule = Schedule(t=np.concatenate(t_all), s=s_cat, sdot=np.concatenate(sd_all))
    return dataclasses.replace(path, schedule=schedule)


def joint_path(
    path: CartesianPath, robot: KR5, q_start: ArrayLike | None = None, criterion: str = "all"
) -> JointPath:
    """The IK along `path` (`KR5.follow`, one call, one branch), each segment sampled evenly, first
    `SAMPLE_STEP` / 2 apart, then twice as densely until its spline is within `SPLINE_TOL`.

    Raises:
        UnreachableError: a sample has no branch. PlanningError: the joint path jumps (the spline's
            error does not shrink as the samples get denser) or needs over `MAX_SAMPLES` samples.
    """
    lengths = path.lengths
    offsets = np.concatenate([[0.0], np.cumsum(lengths)])
    counts = np.maximum(4, np.ceil(lengths / SAMPLE_STEP)).astype(int)  # intervals of the check splines
    before = np.full(len(lengths), np.inf)
    while True:
        local = [np.linspace(0.0, length, 2 * n + 1) for length, n in zip(lengths, counts, strict=True)]
        where = np.concatenate([o + s for o, s in zip(offsets, local, strict=False)])
        poses, _, _, _ = path.evaluate(where)
        q_all = robot.follow(poses, q_start, criterion).q
        qs = np.split(q_all, np.cumsum([len(s) for s in local])[:-1])
        errors, worst = np.array([_spline_error(q) for q in qs]).T
        if (errors < SPLINE_TOL).all():
            return JointPath(tuple(local), tuple(qs), float(errors.max()))
        k = int(np.argmax(errors / SPLINE_TOL))
        if errors[k] > 0.5 * before[k] or 4 * len(where) > MAX_SAMPLES:
            at = int(worst[k]) + sum(len(s) for s in local[:k])
            raise PlanningError(
                f"the joint path jumps near s = {where[at]:.4g} m (its spline misses the IK by"
                f" {errors[k]:.3g} rad however dense the samples): a branch change or a singularity"
                " on the path; no finite joint speed follows it",
                at,
            )
        before = np.where(errors < SPLINE_TOL, 0.0, errors)
        counts = np.where(errors < SPLINE_TOL, counts, 2 * counts)


def _spline_error(q: Array) -> tuple[float, int]:
    """The largest error [rad] of the cubic spline through the even samples q (2n + 1, 6) at the odd
    ones (evenly spaced), and where (the sample's index)."""
    import toppra  # type: ignore[import-untyped]

    even = np.arange(0, len(q), 2)
    spline = toppra.SplineInterpolator(even, q[::2])
    miss = np.abs(spline(even[:-1] + 1) - q[1::2]).max(axis=1)
    k = int(np.argmax(miss))
    return float(miss[k]), 2 * k + 1


def parameterize(
    s: Array, q: Array, grid: Array, max_speed: Array, max_accel: Array, offset: float = 0.0
) -> Array:
    """toppra's fastest path speed sd [m/s] at the grid (m,) [m], from rest to rest, along the joint
    spline through q (n, 6) [rad] at s (n,) [m] within the joint limits [rad/s, rad/s^2]; `offset`
    [m] places the segment on the path in messages. PlanningError if none exists."""
    import toppra
    import toppra.algorithm as algo  # type: ignore[import-untyped]
    import toppra.constraint as constraint  # type: ignore[import-untyped]

    spline = toppra.SplineInterpolator(s, q)
    limits = [
        constraint.JointVelocityConstraint(max_speed),
        constraint.JointAccelerationConstraint(max_accel),
    ]
    solver = algo.TOPPRA(limits, spline, gridpoints=grid)
    result: Any = solver.compute_parameterization(0.0, 0.0, return_data=True)
    sd = result[1]
    code = solver.problem_data.return_code
    if sd is None or not np.isfinite(sd).all() or code != algo.ParameterizationReturnCode.Ok:
        sets = np.asarray(result[3], dtype=np.float64).reshape(len(grid), -1)
        bad = np.flatnonzero(~np.isfinite(sets).all(axis=1))
        k = int(bad[-1]) if bad.size else 0
        raise PlanningError(
            f"toppra finds no timing within the joint limits ({code.value}) at s = {offset + grid[k]:.4g} m"
            " on the path: the joint path is too sharp there for the limits (a singularity?)",
            k,
        )
    out: Array = np.maximum(np.asarray(sd, dtype=np.float64), 0.0)
    out[0] = out[-1] = 0.0  # toppra's rest, to its rounding
    return out


def integrate_time(s: Array, sd: Array, offset: float = 0.0) -> Array:
    """Times t (m,) [s] from 0 at distances s (m,) [m] with path speeds sd (m,) [m/s], for constant
    path acceleration between them: t_(i+1) - t_i = 2 (s_(i+1) - s_i) / (sd_i + sd_(i+1))."""
    pair = sd[1:] + sd[:-1]
    stuck = np.flatnonzero(pair <= 0.0)
    if stuck.size:
        k = int(stuck[0])
        raise PlanningError(
            f"the path speed is 0 on both ends of s = {offset + s[k]:.4g} m: it never moves on", k
        )
    return np.concatenate([[0.0], np.cumsum(2.0 * np.diff(s) / pair)])


def joint_motion(
    path: CartesianPath,
    robot: KR5,
    q_start: ArrayLike | None = None,
    criterion: str = "all",
    step: float = REPORT_STEP,
) -> tuple[Array, Array, Array]:
    """Times t (n,) [s], joint speeds (n, 6) [rad/s] and accelerations (n, 6) [rad/s^2] of `path`:
    central differences of its IK sampled every `step` [s], from 2 steps before the start to 2 after
    the end (at rest there)."""
    t = np.arange(-2.0 * step, path.duration + 2.5 * step, step)
    q = robot.follow(path.poses_at(t), q_start, criterion).q
    speed = (q[2:] - q[:-2]) / (2.0 * step)
    accel = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / step**2
    return t[1:-1], speed, accel


def timing_report(
    original: CartesianPath,
    retimed: CartesianPath,
    robot: KR5 | None = None,
    q_start: ArrayLike | None = None,
    criterion: str = "all",
    max_speed: ArrayLike | None = None,
    max_accel: ArrayLike | None = None,
) -> dict[str, float]:
    """Durations [s] before and after, and the peak joint speed and acceleration over their limits
    before and after (`joint_motion` at 1 ms; a constant-speed profile starts with a speed step,
    whose acceleration so measured is speed / 1 ms). `robot` default: `KR5()`."""
    instance(original, CartesianPath, "original")
    instance(retimed, CartesianPath, "retimed")
    robot = KR5() if robot is None else instance(robot, KR5, "robot")
    speed = axis_limits(max_speed, robot.max_speed, "max_speed")
    accel = axis_limits(max_accel, DEFAULT_MAX_ACCEL, "max_accel")
    out: dict[str, float] = {}
    for key, path in (("before", original), ("after", retimed)):
        _, qd, qdd = joint_motion(path, robot, q_start, criterion)
        out[f"duration_{key}"] = path.duration
        out[f"speed_ratio_{key}"] = float((np.abs(qd) / speed).max())
        out[f"accel_ratio_{key}"] = float((np.abs(qdd) / accel).max())
    return out
