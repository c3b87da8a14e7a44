"""Feasible timing of a Cartesian path: the same geometry, re-timed time-optimally (TOPP-RA) so that
no joint exceeds its speed or acceleration limit, from rest to rest (`--timing feasible`).

The joint path q(s) of each segment comes from the closed-form IK on one branch (as the analytic
planner), sampled densely enough that a cubic spline through it is within `SPLINE_TOL` of the IK
between the samples. toppra then finds the fastest path speed sd(s) on a grid under the limits; the
times follow from dt = 2 ds / (sd_i + sd_(i+1)) (constant path acceleration between grid points, which
the Schedule's cubic Hermite pieces reproduce exactly). Every segment starts and ends at rest, as a
LIN/CIRC move does: a corner between segments can only be passed at rest.

With the run's inverse dynamics (`dynamics`, tau(q, qdot, qddot) [N m], built by the sim layer) the
drives' torque is a limit too, within `TORQUE_SHARE` of each one's: toppra's torque constraint
a(s) sdd + b(s) sd^2 + c(s) <= share x limit, its coefficients from the inverse dynamics at the grid.
The joints' damping is linear in sd, which toppra's form cannot hold: it is bounded by its value at
the kinematic timing's sd (the torque-limited timing is nowhere faster). PTP moves keep their own
timing (`kr5sim.planning.ptp.within_drives` fits them to the drives); the lines and circles between
them start from where the move before left the arm.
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
from kr5sim.planning.ptp import MAX_ACCEL, TORQUE_SHARE, Dynamics, axis_limits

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


def feasible(  # noqa: PLR0913  (the IK branch, the joints' and the drives' limits: each a documented keyword)
    path: CartesianPath,
    robot: KR5,
    q_start: ArrayLike | None = None,
    criterion: str = "all",
    max_speed: ArrayLike | None = None,
    max_accel: ArrayLike | None = None,
    gridpoints: int | None = None,
    within_request: bool = True,
    dynamics: Dynamics | None = None,
    torque_limit: ArrayLike | None = None,
    torque_share: float = TORQUE_SHARE,
) -> CartesianPath:
    """`path` re-timed time-optimally within the joint limits, at rest at each segment's ends.

    Args:
        path: the path to re-time
        robot: the arm
        q_start: the configuration the arm starts from (6,) [rad], as the analytic planner's
            (`KR5.follow`); None: `home`
        criterion: the branch selection criterion (`CRITERIA`)
        max_speed: joint speed limits (6,) or one number [rad/s]; default the KR5's `max_speed`.
        max_accel: joint acceleration limits (6,) or one number [rad/s^2]; default `DEFAULT_MAX_ACCEL`.
        gridpoints: toppra's grid intervals over the whole path (default `GRIDPOINTS`).
        within_request: the path's own speed and acceleration [m/s, m/s^2] are limits too (never
            faster than asked, slower where a joint needs it); False: as fast as the joints allow.
        dynamics: the run's inverse dynamics, tau (n, 6) [N m] of q, qdot, qddot (n, 6)
            (`kr5sim.sim.inverse_dynamics`), or None (kinematic limits only).
        torque_limit: the drives' limits (6,) [N m] (default the callable's `force_limit`).
        torque_share: the share of them the timing may ask [-].

    Returns:
        The same segments with a `Schedule`.

    Raises:
        UnreachableError: the IK fails along the path.
        PlanningError: no timing exists.
    """
    instance(path, CartesianPath, "path", "a line, circle or load_path()")
    instance(robot, KR5, "robot")
    check_criterion(criterion)
    speed = axis_limits(max_speed, robot.max_speed, "max_speed")
    accel = axis_limits(max_accel, DEFAULT_MAX_ACCEL, "max_accel")
    total = GRIDPOINTS if gridpoints is None else whole(gridpoints, "gridpoints", minimum=10)
    torque = None
    if dynamics is not None:
        given = getattr(dynamics, "force_limit", None) if torque_limit is None else torque_limit
        if given is None:
            raise InputError("give the drives' limits [N m] with the inverse dynamics", arg="torque_limit")
        torque = (dynamics, axis_limits(given, given, "torque_limit") * torque_share)
    offsets = np.concatenate([[0.0], np.cumsum(path.lengths)])
    moving = float(path.lengths[~path.timed].sum())
    t_all, s_all, sd_all = [np.zeros(1)], [np.zeros(1)], [np.zeros(1)]
    start = None if q_start is None else np.asarray(q_start, dtype=np.float64)
    for first, last in _runs(path.timed):
        if path.timed[first]:  # a PTP move: its parameter is its time (sdot 1), a point apart at each end
            t0 = t_all[-1][-1] + PTP_JOIN
            t_all.append(np.array([t0, t0 + path.lengths[first]]))
            s_all.append(offsets[first] + np.array([0.0, path.lengths[first]]))
            sd_all.append(np.ones(2))
            move: Any = path.segments[first]
            start = move.trajectory.q_goal
            t_all.append(t_all[-1][-1:] + PTP_JOIN)
            s_all.append(s_all[-1][-1:].copy())
            sd_all.append(np.zeros(1))
            continue
        part = dataclasses.replace(
            path,
            segments=path.segments[first:last],
            speeds=path.speeds[first:last],
            accels=None if path.accels is None else path.accels[first:last],
            schedule=None,
        )
        joints = joint_path(part, robot, start, criterion if start is None else _later(criterion))
        for k, (s, q) in zip(range(first, last), zip(joints.s, joints.q, strict=True), strict=True):
            count = max(MIN_GRID, round(total * s[-1] / moving))
            grid = np.linspace(0.0, s[-1], count + 1)
            v_max, a_max = speed, accel
            if within_request:  # the path's own speed and acceleration as limits on s, a seventh coordinate
                q = np.column_stack([q, s])
                asked = path.accels[k] if path.accels is not None else UNLIMITED
                v_max, a_max = np.append(speed, path.speeds[k]), np.append(accel, asked)
            sd = parameterize(s, q, grid, v_max * (1 - HEADROOM), a_max * (1 - HEADROOM), offsets[k], torque)
            t = integrate_time(grid, sd, offsets[k])
            t_all.append(t_all[-1][-1] + t[1:])
            s_all.append(offsets[k] + grid[1:])
            sd_all.append(sd[1:])
        start = joints.q[-1][-1]
    s_cat = np.concatenate(s_all)
    s_cat[-1] = path.length  # the sum of the segments' lengths, to the last bit
    schedule = Schedule(t=np.concatenate(t_all), s=s_cat, sdot=np.concatenate(sd_all))
    return dataclasses.replace(path, schedule=schedule)


PTP_JOIN = 1e-9  # [s] between a line's end at rest and a PTP move's first knot (sdot 0, then 1)


def _runs(timed: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(first, last + 1) of each PTP move alone and of each run of lines and circles between them."""
    out, first = [], 0
    for k in range(1, len(timed) + 1):
        if k == len(timed) or timed[k] or timed[k - 1]:
            out.append((first, k))
            first = k
    return out


def _later(criterion: str) -> str:
    """The criterion a run continuing from a configuration follows ("manipulability" picks a start)."""
    return "all" if criterion == "manipulability" else criterion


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
    s: Array,
    q: Array,
    grid: Array,
    max_speed: Array,
    max_accel: Array,
    offset: float = 0.0,
    torque: tuple[Dynamics, Array] | None = None,
) -> Array:
    """toppra's fastest path speed sd [m/s] at the grid (m,) [m], from rest to rest, along the joint
    spline through q (n, 6 or 7) [rad] at s (n,) [m] within the joint limits [rad/s, rad/s^2] (and,
    given `torque` = (inverse dynamics, limits (6,) [N m]), the joints' torque: a second pass bounded
    by the first's sd); `offset` [m] places the segment on the path in messages. PlanningError if
    none exists."""
    import toppra
    import toppra.constraint as constraint  # type: ignore[import-untyped]

    spline = toppra.SplineInterpolator(s, q)
    limits = [
        constraint.JointVelocityConstraint(max_speed),
        constraint.JointAccelerationConstraint(max_accel),
    ]
    sd = _solve(limits, spline, grid, offset, "the joint limits")
    if torque is None:
        return sd
    limits.append(_torque_constraint(spline, grid, torque[0], torque[1], sd))
    return _solve(limits, spline, grid, offset, "the drives' torque limits")


def torque_coefficients(spline: Any, grid: Array, dynamics: Dynamics) -> tuple[Array, Array, Array, Array]:
    """The torque [N m] along a joint spline (its first 6 coordinates) at the grid (m,) [m] as
    tau = a sdd + b sd^2 + c + d sd, each (m, 6): a = M q', b = M q'' + C(q'), c gravity, d damping q'
    (the velocity terms split by their degree: two calls at q' and 2 q')."""
    q, qs, qss = (np.asarray(spline(grid, k), dtype=np.float64)[:, :6] for k in (0, 1, 2))
    zero = np.zeros_like(q)
    c = dynamics(q, zero, zero)
    once = dynamics(q, qs, zero) - c
    damping = 2.0 * once - 0.5 * (dynamics(q, 2.0 * qs, zero) - c)
    a = dynamics(q, zero, qs) - c
    b = dynamics(q, zero, qss) - c + once - damping
    return a, b, c, damping


def _torque_constraint(spline: Any, grid: Array, dynamics: Dynamics, limit: Array, sd_bound: Array) -> Any:
    """toppra's linear torque constraint |a sdd + b sd^2 + c| <= limit - |d| sd_bound at each grid
    point (`torque_coefficients`; the 7th coordinate, the path's own, unconstrained)."""
    import toppra.constraint as constraint

    a, b, c, d = torque_coefficients(spline, grid, dynamics)
    dof = spline.dof
    pad = np.zeros((len(grid), dof - 6))
    a, b, c = (np.hstack([x, pad]) for x in (a, b, c))
    room = np.hstack([limit - np.abs(d) * sd_bound[:, None], np.full((len(grid), dof - 6), UNLIMITED)])
    eye = np.vstack([np.eye(dof), -np.eye(dof)])
    params = constraint.canlinear_colloc_to_interpolate(
        a, b, c, np.repeat(eye[None], len(grid), axis=0), np.hstack([room, room]), None, None, grid
    )

    class Torque(constraint.LinearConstraint):  # type: ignore[misc]
        """The drives' torque on a grid, coefficients computed once (toppra's JointTorqueConstraint
        calls the inverse dynamics point by point and has no damping term)."""

        def __init__(self) -> None:
            super().__init__()
            self.dof, self.identical = dof, False
            self.set_discretization_type(constraint.DiscretizationType.Interpolation)

        def compute_constraint_params(self, path: Any, gridpoints: Array) -> Any:
            return params

    return Torque()


def torque_peak(s: Array, q: Array, grid: Array, sd: Array, dynamics: Dynamics, limit: Array) -> Array:
    """(6,) each joint's peak |torque| over `limit` (6,) [N m] at the grid points of a timing sd [m/s]
    along the joint spline through q at s (as `parameterize`), sdd from constant path acceleration
    between grid points (the larger of the two intervals' at each point)."""
    import toppra

    a, b, c, d = torque_coefficients(toppra.SplineInterpolator(s, q), grid, dynamics)
    sdd = np.diff(sd**2) / (2.0 * np.diff(grid))
    out = np.zeros(6)
    for u in (np.append(sdd, 0.0), np.insert(sdd, 0, 0.0)):
        tau = a * u[:, None] + b * (sd**2)[:, None] + c + d * sd[:, None]
        out = np.maximum(out, (np.abs(tau) / limit).max(axis=0))
    return out


def _solve(limits: list[Any], spline: Any, grid: Array, offset: float, within: str) -> Array:
    """toppra's fastest sd [m/s] at the grid under `limits`, from rest to rest; PlanningError if none."""
    import toppra.algorithm as algo  # type: ignore[import-untyped]

    solver = algo.TOPPRA(limits, spline, gridpoints=grid)
    result: Any = solver.compute_parameterization(0.0, 0.0, return_data=True)
    sd = result[1]
    code = solver.problem_data.return_code
    if sd is None or not np.isfinite(sd).all() or code != algo.ParameterizationReturnCode.Ok:
        sets = np.asarray(result[3], dtype=np.float64).reshape(len(grid), -1)
        bad = np.flatnonzero(~np.isfinite(sets).all(axis=1))
        k = int(bad[-1]) if bad.size else 0
        raise PlanningError(
            f"toppra finds no timing within {within} ({code.value}) at s = {offset + grid[k]:.4g} m"
            " on the path: the joint path is too sharp there for the limits (a singularity?, a load"
            " too heavy?)",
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
    whose acceleration so measured is speed / 1 ms). `robot` default: `KR5()`.

    Args:
        original: the path as given
        retimed: the path re-timed (`feasible`)
        robot: the arm; None: `KR5()`
        q_start: the configuration the arm starts from (6,) [rad]; None: `home`
        criterion: the branch selection criterion (`CRITERIA`)
        max_speed: joint speed limits (6,) or one number [rad/s]; None: the KR5's
        max_accel: joint acceleration limits (6,) or one number [rad/s^2]; None: `DEFAULT_MAX_ACCEL`

    Returns:
        {"duration_before", "duration_after" [s], "speed_ratio_before", "speed_ratio_after",
        "accel_ratio_before", "accel_ratio_after" [-]}.
    """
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


def path_joints(
    path: CartesianPath,
    robot: KR5,
    t: Array,
    q_start: ArrayLike | None = None,
    criterion: str = "all",
) -> Array:
    """Joint values (n, 6) [rad] of `path` at increasing times t (n,) [s]: its PTP moves' own
    trajectories, its lines and circles by the closed-form IK from where the arm is (`KR5.follow`)."""
    s, _ = path.timing(t)
    seg = path._segment_of(s)
    offsets = np.concatenate([[0.0], np.cumsum(path.lengths)])
    q = np.empty((len(t), 6))
    previous = None if q_start is None else np.asarray(q_start, dtype=np.float64)
    cuts = np.flatnonzero(np.diff(path.timed[seg].astype(np.int8))) + 1
    for idx in np.split(np.arange(len(t)), cuts):
        if path.timed[seg[idx[0]]]:
            for k in np.unique(seg[idx]):
                on = idx[seg[idx] == k]
                q[on] = path.segments[k].trajectory.at(s[on] - offsets[k])[0]
        else:
            poses, _, _, _ = path.evaluate(s[idx])
            q[idx] = robot.follow(poses, previous, criterion if previous is None else _later(criterion)).q
            criterion = _later(criterion)
        previous = q[idx[-1]]
    return q


REPORT_SAMPLES = 200_000  # the most samples a torque report takes (a longer path: a coarser step)


def torque_ratio(
    path: CartesianPath,
    robot: KR5,
    dynamics: Dynamics,
    *,
    limit: ArrayLike | None = None,
    q_start: ArrayLike | None = None,
    criterion: str = "all",
    step: float = REPORT_STEP,
) -> Array:
    """(6,) each joint's peak |torque| along `path` over its drive's limit (`dynamics`'s inverse
    dynamics [N m] of the joint motion `path_joints` sampled every `step` [s], central differences;
    `limit` (6,) [N m], default the callable's `force_limit`).

    Args:
        path: the path
        robot: the arm
        dynamics: inverse dynamics tau(q, qdot, qddot) (n, 6) [N m]
        limit: the drives' torque limits (6,) [N m]; None: `dynamics.force_limit`
        q_start: the configuration the arm starts from (6,) [rad]; None: `home`
        criterion: the branch selection criterion (`CRITERIA`)
        step: the sampling step [s]
    """
    given = getattr(dynamics, "force_limit", None) if limit is None else limit
    if given is None:
        raise InputError("give the drives' limits [N m] with the inverse dynamics", arg="limit")
    tau_max = axis_limits(given, given, "limit")
    step = max(step, path.duration / REPORT_SAMPLES)  # a long path: at most REPORT_SAMPLES samples
    t = np.arange(-2.0 * step, path.duration + 2.5 * step, step)
    q = path_joints(path, robot, t, q_start, criterion)
    speed = (q[2:] - q[:-2]) / (2.0 * step)
    accel = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / step**2
    out: Array = (np.abs(dynamics(q[1:-1], speed, accel)) / tau_max).max(axis=0)
    return out
