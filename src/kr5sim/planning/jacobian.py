"""The Jacobian planners, step by step in joint space (paper eq. 14 and 15, and a closed-loop IK).

- `jacobian` (eq. 14, open loop): theta_k = theta_{k-1} + J(theta_{k-1})^-1 dx_k, dx_k the desired pose
  increment [rotation vector of R_k R_{k-1}^T; p_k - p_{k-1}]. The error accumulates, as in Table 3.
- `pinv` (eq. 15) on the position-only task (J's three linear rows), where a 3-dimensional null space
  exists: theta_k = theta_{k-1} + J^+ dp_k + (I - J^+ J) dphi_k, J^+ = J^T (J J^T)^-1, dphi_k a step
  down the gradient of the joints' squared distance from mid-range (joint-limit avoidance). The
  orientation is then free: it is reported, not controlled. Open loop like eq. 14.
- `clik` (not in the paper): closed-loop IK. At each sample it corrects the full pose error between
  the desired pose and the FK of its own angles with damped least squares, dq = J^T (J J^T +
  lambda^2 I)^-1 e, up to `iterations` times; lambda grows from 0 as the smallest singular value
  of J falls below `DLS_SIGMA` (Maciejewski's schedule), so it stays bounded at singularities.
"""

from __future__ import annotations

import math
import operator
import time
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import real
from kr5sim.errors import InputError, PlanningError
from kr5sim.geometry import as_array, matrix_to_rotvec, pose_error
from kr5sim.kinematics import KR5
from kr5sim.planning.diagnostics import Plan, finish
from kr5sim.planning.sampling import Samples, blocks

Array = NDArray[np.float64]
Columns = Sequence[Sequence[float]]  # a pose's columns x, y, z, p as float triples

MAX_STEP = math.pi  # [rad] an open-loop step larger than this on any joint means J is (near) singular
NULL_GAIN = 1.0  # [rad/m] pinv's null-space step: joint travel toward mid-range per metre of path
DLS_SIGMA = 0.04  # clik: damping starts below this smallest singular value of J
DLS_LAMBDA = 0.04  # clik: the damping factor at sigma_min = 0
CLIK_ITERATIONS = 3  # clik: corrections per sample (fewer when the error is already below CLIK_TOL)
"""clik's corrections per sample (fewer when the error is already below its tolerance)."""
CLIK_TOL = 1e-12  # [m and rad]
_BELOW_TOL = CLIK_TOL.__gt__  # x < CLIK_TOL, as a function for map()


def pose_increments(poses: Array) -> Array:
    """Eq. 14's desired pose increments dx_k (N - 1, 6) between poses (N, 4, 4): [rotation vector of
    R_k R_(k-1)^T [rad]; p_k - p_(k-1) [m]].

    Args:
        poses: the path's poses (N, 4, 4) [m]
    """
    rot = poses[:, :3, :3]
    angular = matrix_to_rotvec(rot[1:] @ np.swapaxes(rot[:-1], -1, -2))
    linear = np.diff(poses[:, :3, 3], axis=0)
    return np.concatenate([angular, linear], axis=-1)


def _increments(poses: Array) -> Iterator[tuple[int, Array]]:
    """`pose_increments` of poses (N, 4, 4) in `blocks` of steps: (k, dx), dx (m, 6) the increments
    to samples k + 1 .. k + m."""
    for part in blocks(len(poses) - 1):
        yield part.start, pose_increments(poses[part.start : part.stop + 1])


def _singular_jacobian(q: Sequence[float], k: int) -> PlanningError:
    return PlanningError(
        f"the Jacobian at sample {k - 1}'s angles q = {np.round(np.degrees(q), 2).tolist()} deg is singular"
        f" or so near it that eq. 14 asks for more than {MAX_STEP:.2f} rad on a joint in one step; plan"
        " with the clik planner (damped least squares) or the analytic one",
        k,
    )


def plan_jacobian(robot: KR5, samples: Samples, q_start: ArrayLike) -> Plan:
    """The paper's eq. 14, open loop from `q_start` (6,) [rad].

    J^-1 dx is solved by block elimination on the wrist partition (`solve_jacobian_one`): the same
    dq as the 6x6 solve, in plain floats.
    """
    tic = time.perf_counter()
    q = np.empty((len(samples), 6))
    prev = as_array(q_start, (6,), "q_start").tolist()
    q[0] = prev
    solve, below = robot.solve_jacobian_one, MAX_STEP.__gt__  # below(x): x < MAX_STEP
    for lo, dx in _increments(samples.pose):
        rows = []
        for k, step in enumerate(dx.tolist(), start=lo + 1):
            dq = solve(prev, step)
            if dq is None or not all(map(below, map(abs, dq))):  # also catches NaN
                raise _singular_jacobian(prev, k)
            prev = list(map(operator.add, prev, dq))
            rows.append(prev)
        q[lo + 1 : lo + 1 + len(rows)] = rows
    elapsed = time.perf_counter() - tic
    return finish(robot, "jacobian", None, samples, q, elapsed)


def plan_pinv(
    robot: KR5, samples: Samples, q_start: ArrayLike, null_gain: float = NULL_GAIN, task: str = "position"
) -> Plan:
    """Eq. 15 on the position-only task (or the full pose, where the null space is empty).

    Args:
        null_gain: [rad/m] the null-space step dphi_k = -null_gain |dp_k| (q - q_mid) / half_range,
            a move toward mid-range of at most null_gain rad per metre travelled; 0 turns it off.
        task: "position" (3 rows, 3-dimensional null space) or "pose" (eq. 15 reduces to eq. 14).
    """
    if task not in ("position", "pose"):
        raise InputError(f"pinv task must be 'position' or 'pose', got {task!r}")
    null_gain = real(null_gain, "null_gain")
    if null_gain < 0:
        raise InputError(f"null_gain must be >= 0 rad/m, got {null_gain}")
    rows = slice(3, 6) if task == "position" else slice(0, 6)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    tic = time.perf_counter()
    q = np.empty((len(samples), 6))
    q[0] = as_array(q_start, (6,), "q_start")
    for first, dx in _increments(samples.pose):
        for k, step in enumerate(dx, start=first + 1):
            _, full = robot.pose_and_jacobian_one(q[k - 1].tolist())
            jac = full[rows]
            try:
                pinv = jac.T @ np.linalg.inv(jac @ jac.T)
            except np.linalg.LinAlgError:
                pinv = np.full(jac.T.shape, np.inf)
            dphi = -null_gain * np.linalg.norm(step[3:]) * (q[k - 1] - mid) / half
            dq = pinv @ step[rows] + dphi - pinv @ (jac @ dphi)
            if not np.all(np.abs(dq) < MAX_STEP):
                raise PlanningError("J J^T is singular here, so eq. 15's pseudo-inverse does not exist", k)
            q[k] = q[k - 1] + dq
    elapsed = time.perf_counter() - tic
    return finish(robot, "pinv", None, samples, q, elapsed, task=task)


def plan_clik(robot: KR5, samples: Samples, q_start: ArrayLike, iterations: int = CLIK_ITERATIONS) -> Plan:
    """Closed-loop IK with damped least squares; `iterations` corrections per sample (>= 1), each
    sample's starting from the last (`clik_solve`)."""
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise InputError(f"clik iterations must be a whole number >= 1, got {iterations!r}")
    q = np.empty((len(samples), 6))
    prev = as_array(q_start, (6,), "q_start").tolist()
    q[0] = prev
    tic = time.perf_counter()
    for part in blocks(len(samples) - 1):  # samples 1.. in blocks
        lo, hi = part.start + 1, part.stop + 1
        rows = []
        for target in np.swapaxes(samples.pose[lo:hi, :3], 1, 2).tolist():  # columns x, y, z, p
            prev = clik_solve(robot, prev, target, iterations)
            rows.append(prev)
        q[lo:hi] = rows
    elapsed = time.perf_counter() - tic
    return finish(robot, "clik", None, samples, q, elapsed)


def clik_solve(robot: KR5, q: list[float], target: Columns, iterations: int = CLIK_ITERATIONS) -> list[float]:
    """Up to `iterations` damped least-squares corrections of q (6,) [rad] toward the pose whose columns
    x, y, z, p are `target` (fewer once the error is below CLIK_TOL).

    In plain floats: FK, pose error and, where a bound proves sigma_min(J) >= DLS_SIGMA (no damping),
    dq = J^-1 e by the wrist partition; elsewhere numpy's SVD sets the damping (`dls_step`).

    Args:
        robot: the arm
        q: the configuration to correct (6,) [rad]
        target: the target pose's columns x, y, z (unit vectors) and p [m], as lists
        iterations: the most corrections (>= 1)
    """
    for _ in range(iterations):
        fk = robot.wrist_fk_one(q)
        err = _pose_error_floats(target, fk[0])
        if all(map(_BELOW_TOL, map(abs, err))):  # NaN keeps correcting, as max(|e|) < tol would
            break
        dq = robot.wrist_solve_one(fk, err, DLS_SIGMA)
        if dq is None:  # sigma_min(J) may be below DLS_SIGMA: damp by the SVD
            dq = dls_step(robot.pose_and_jacobian_one(q)[1], np.array(err)).tolist()
        q = list(map(operator.add, q, dq))
    return q


def dls_step(jac: Array, err: Array) -> Array:
    """Damped least-squares step J^T (J J^T + lambda^2 I)^-1 err, lambda from sigma_min (see module).

    Args:
        jac: the Jacobian (6, 6)
        err: the pose error (6,) [rad, m] ([angular; linear])

    Returns:
        The joint step dq (6,) [rad].
    """
    u, sigma, vt = np.linalg.svd(jac)
    smallest = sigma[-1]
    lam2 = 0.0 if smallest >= DLS_SIGMA else (1.0 - (smallest / DLS_SIGMA) ** 2) * DLS_LAMBDA**2
    step: Array = vt.T @ ((sigma / (sigma**2 + lam2)) * (u.T @ err))
    return step


def _pose_error_floats(desired: Columns, actual: Columns) -> list[float]:
    """`pose_error` [rad, m] of one pose pair given by their columns; the general formula beyond 90 deg.

    vee(R_d R_a^T - R_a R_d^T) is the sum of a x d over the axis pairs, trace(R_d R_a^T) of a . d.
    """
    (xd, yd, zd, pd), (xa, ya, za, pa) = desired, actual
    v0 = xa[1] * xd[2] - xa[2] * xd[1] + ya[1] * yd[2] - ya[2] * yd[1] + za[1] * zd[2] - za[2] * zd[1]
    v1 = xa[2] * xd[0] - xa[0] * xd[2] + ya[2] * yd[0] - ya[0] * yd[2] + za[2] * zd[0] - za[0] * zd[2]
    v2 = xa[0] * xd[1] - xa[1] * xd[0] + ya[0] * yd[1] - ya[1] * yd[0] + za[0] * zd[1] - za[1] * zd[0]
    trace = (
        xa[0] * xd[0]
        + xa[1] * xd[1]
        + xa[2] * xd[2]
        + ya[0] * yd[0]
        + ya[1] * yd[1]
        + ya[2] * yd[2]
        + za[0] * zd[0]
        + za[1] * zd[1]
        + za[2] * zd[2]
    )
    cos = (trace - 1.0) / 2.0
    if cos < 0.0:  # beyond 90 deg: the general (robust) formula
        general: list[float] = pose_error(_matrix(desired), _matrix(actual)).tolist()
        return general
    sin2 = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)  # 2 sin(angle)
    angle = math.atan2(sin2 / 2.0, cos)
    scale = 0.5 if sin2 < 1e-300 else angle / sin2
    return [scale * v0, scale * v1, scale * v2, pd[0] - pa[0], pd[1] - pa[1], pd[2] - pa[2]]


def _matrix(columns: Columns) -> Array:
    out = np.eye(4)
    out[:3] = np.transpose(columns)
    return out


def _pose_error_one(desired: Array, actual: Array) -> Array:
    """`_pose_error_floats` of two (4, 4) poses."""
    return np.array(_pose_error_floats(desired[:3].T.tolist(), actual[:3].T.tolist()))
