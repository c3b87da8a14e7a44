"""Planners: joint targets for path samples, from the closed-form IK or from the Jacobian.

- `analytic` (paper section 2.1): the closed-form IK at every sample, one branch chosen per step by a
  selection criterion (`kr5sim.selection`), A4/A6 kept on the 2 pi-equivalent nearest the last step.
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

Every planner returns a `Plan`: the joint targets and, per sample, the branch the configuration is
on, singularity and branch-change flags, joint limits, the joint speeds each step needs against the
KR5's maximum speeds (infeasible steps flagged, never hidden) and the planner's own kinematic error:
the FK of its joint targets against the desired pose.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError, PlanningError
from kr5sim.ik import BRANCH_LABELS
from kr5sim.kinematics import DH, pose_and_jacobian_one, solve_jacobian_one
from kr5sim.paths import Samples
from kr5sim.robot import KR5
from kr5sim.rotations import as_array, matrix_to_rotvec, pose_error, rotation_angle
from kr5sim.selection import check_criterion

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

PLANNERS = ("analytic", "jacobian", "pinv", "clik")
MAX_STEP = math.pi  # [rad] an open-loop step larger than this on any joint means J is (near) singular
NULL_GAIN = 1.0  # [rad/m] pinv's null-space step: joint travel toward mid-range per metre of path
DLS_SIGMA = 0.04  # clik: damping starts below this smallest singular value of J
DLS_LAMBDA = 0.04  # clik: the damping factor at sigma_min = 0
CLIK_ITERATIONS = 3  # clik: corrections per sample (fewer when the error is already below CLIK_TOL)
CLIK_TOL = 1e-12  # [m and rad]


@dataclass(frozen=True)
class Plan:
    """Joint targets for path samples, with per-sample diagnostics.

    Attributes:
        planner, criterion: how it was made (`criterion` is None for the Jacobian planners).
        samples: the path samples planned for.
        q: (N, 6) joint targets [rad].
        slot: (N,) IK branch slot of each configuration (`kr5sim.ik.BRANCH_LABELS`), -1 if none.
        singular: (N,) the configuration is at a wrist, shoulder or elbow singularity (IK flags).
        branch_change: (N,) the branch differs from the previous sample's.
        within_limits: (N,) every joint is inside its range.
        joint_speed: (N, 6) |q_k - q_(k-1)| / (t_k - t_(k-1)) [rad/s]; 0 at sample 0.
        max_speed: (6,) the KR5's maximum joint speeds [rad/s] the steps are checked against.
        speed_ratio: (N,) the largest joint_speed / max_speed over the six joints.
        feasible: (N,) speed_ratio <= 1: the KR5 can make the step in its time.
        pos_error: (N,) |p(FK(q)) - p_desired| [m]: the planner's own kinematic error.
        ori_error: (N,) angle between FK(q)'s and the desired orientation [rad].
        elapsed_s: wall time the planner took to compute q [s] (diagnostics excluded).
        task: "pose", or "position" for pinv's reduced task.
    """

    planner: str
    criterion: str | None
    samples: Samples
    q: Array
    slot: NDArray[np.int_]
    singular: Mask
    branch_change: Mask
    within_limits: Mask
    joint_speed: Array
    max_speed: Array
    speed_ratio: Array
    feasible: Mask
    pos_error: Array
    ori_error: Array
    elapsed_s: float
    task: str = "pose"

    @property
    def labels(self) -> list[str]:
        """Branch label per sample ("none" where the configuration matches no branch)."""
        return [BRANCH_LABELS[s] if s >= 0 else "none" for s in self.slot]

    def summary(self) -> dict[str, Any]:
        """The plan's headline numbers as JSON-ready values (errors in mm and deg)."""
        pos_mm = self.pos_error * 1e3
        return {
            "planner": self.planner,
            "criterion": self.criterion,
            "task": self.task,
            "samples": len(self.q),
            "duration_s": float(self.samples.t[-1]),
            "pos_err_max_mm": float(pos_mm.max()),
            "pos_err_rms_mm": float(np.sqrt(np.mean(pos_mm**2))),
            "pos_err_final_mm": float(pos_mm[-1]),
            "ori_err_max_deg": float(np.degrees(self.ori_error.max())),
            "ori_err_final_deg": float(np.degrees(self.ori_error[-1])),
            "branch_changes": int(self.branch_change.sum()),
            "singular_samples": int(self.singular.sum()),
            "limit_violations": int((~self.within_limits).sum()),
            "infeasible_steps": int((~self.feasible).sum()),
            "speed_ratio_max": float(self.speed_ratio.max()),
            "time_s": self.elapsed_s,
        }


def plan(
    robot: KR5,
    samples: Samples,
    planner: str = "analytic",
    criterion: str = "all",
    q_start: ArrayLike | None = None,
    **options: Any,
) -> Plan:
    """Run one of `PLANNERS` on the samples; `options` go to it (see the plan_* functions)."""
    if planner == "analytic":
        _check_options(planner, plan_analytic, options)
        return plan_analytic(robot, samples, criterion, q_start, **options)
    if planner not in PLANNERS:
        raise InputError(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    start = start_configuration(robot, samples, criterion, q_start)
    run = {"jacobian": plan_jacobian, "pinv": plan_pinv, "clik": plan_clik}[planner]
    _check_options(planner, run, options)
    return run(robot, samples, start, **options)


def _check_options(planner: str, fn: Any, options: dict[str, Any]) -> None:
    """InputError naming an option the planner does not take."""
    fixed = ("robot", "samples", "q_start", "criterion")
    taken = [p for p in inspect.signature(fn).parameters if p not in fixed]
    unknown = sorted(set(options) - set(taken))
    if unknown:
        offer = ", ".join(taken) or "none"
        raise InputError(f"planner {planner!r} takes no option {unknown[0]!r} (its options: {offer})")


def start_configuration(
    robot: KR5, samples: Samples, criterion: str = "all", q_start: ArrayLike | None = None
) -> Array:
    """The Jacobian planners' start: the analytic branch at the first sample that `criterion` picks
    from `q_start` (default `home`; eq. 9 for manipulability), so that the start is on the path."""
    start = None if q_start is None else as_array(q_start, (6,), "q_start")
    first: Array = robot.follow(samples.pose[:1], start, criterion).q[0].copy()
    return first


def plan_analytic(
    robot: KR5, samples: Samples, criterion: str = "all", q_start: ArrayLike | None = None
) -> Plan:
    """Closed-form IK per sample with one branch chosen per step (see `KR5.follow`)."""
    check_criterion(criterion)
    tic = time.perf_counter()
    path = robot.follow(samples.pose, q_start, criterion)
    elapsed = time.perf_counter() - tic
    return _finish(robot, "analytic", criterion, samples, path.q, elapsed, path.slot, path.singular)


def _increments(samples: Samples) -> Array:
    """Desired pose increments dx_k (N - 1, 6): [rotation vector of R_k R_(k-1)^T; p_k - p_(k-1)]."""
    rot = samples.pose[:, :3, :3]
    angular = matrix_to_rotvec(rot[1:] @ np.swapaxes(rot[:-1], -1, -2))
    linear = np.diff(samples.pose[:, :3, 3], axis=0)
    return np.concatenate([angular, linear], axis=-1)


def _singular_jacobian(q: Sequence[float], k: int) -> PlanningError:
    return PlanningError(
        f"the Jacobian at sample {k - 1}'s angles q = {np.round(np.degrees(q), 2).tolist()} deg is singular"
        f" or so near it that eq. 14 asks for more than {MAX_STEP:.2f} rad on a joint in one step; plan"
        " with --planner clik (damped least squares) or analytic",
        k,
    )


def plan_jacobian(robot: KR5, samples: Samples, q_start: ArrayLike) -> Plan:
    """The paper's eq. 14, open loop from `q_start` (6,) [rad].

    J^-1 dx is solved by block elimination on the wrist partition (`solve_jacobian_one`): the same
    dq as the 6x6 solve, in plain floats.
    """
    tic = time.perf_counter()
    q = [as_array(q_start, (6,), "q_start").tolist()]
    dx = _increments(samples).tolist()
    dh = robot.dh_floats
    for k in range(1, len(samples)):
        prev = q[-1]
        dq = solve_jacobian_one(prev, dx[k - 1], dh)
        if dq is None or not all(abs(v) < MAX_STEP for v in dq):  # also catches NaN
            raise _singular_jacobian(prev, k)
        q.append([a + b for a, b in zip(prev, dq, strict=True)])
    elapsed = time.perf_counter() - tic
    return _finish(robot, "jacobian", None, samples, np.array(q), elapsed)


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
    if not np.isfinite(null_gain) or null_gain < 0:
        raise InputError(f"null_gain must be >= 0 rad/m, got {null_gain}")
    rows = slice(3, 6) if task == "position" else slice(0, 6)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    tic = time.perf_counter()
    dx = _increments(samples)
    q = np.empty((len(samples), 6))
    q[0] = as_array(q_start, (6,), "q_start")
    dh = robot.dh_floats
    for k in range(1, len(samples)):
        _, full = _pose_and_jacobian(q[k - 1], dh)
        jac = full[rows]
        try:
            pinv = jac.T @ np.linalg.inv(jac @ jac.T)
        except np.linalg.LinAlgError:
            pinv = np.full(jac.T.shape, np.inf)
        dphi = -null_gain * np.linalg.norm(dx[k - 1, 3:]) * (q[k - 1] - mid) / half
        dq = pinv @ dx[k - 1, rows] + dphi - pinv @ (jac @ dphi)
        if not np.all(np.abs(dq) < MAX_STEP):
            raise PlanningError("J J^T is singular here, so eq. 15's pseudo-inverse does not exist", k)
        q[k] = q[k - 1] + dq
    elapsed = time.perf_counter() - tic
    return _finish(robot, "pinv", None, samples, q, elapsed, task=task)


def plan_clik(robot: KR5, samples: Samples, q_start: ArrayLike, iterations: int = CLIK_ITERATIONS) -> Plan:
    """Closed-loop IK with damped least squares; `iterations` corrections per sample (>= 1)."""
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise InputError(f"clik iterations must be a whole number >= 1, got {iterations!r}")
    q = np.empty((len(samples), 6))
    q[0] = as_array(q_start, (6,), "q_start")
    dh = robot.dh_floats
    tic = time.perf_counter()
    for k in range(1, len(samples)):
        qk = q[k - 1].copy()
        target = samples.pose[k]
        for _ in range(iterations):
            pose, jac = _pose_and_jacobian(qk, dh)
            err = _pose_error_one(target, pose)
            if max(abs(err).max(), 0.0) < CLIK_TOL:
                break
            qk += dls_step(jac, err)
        q[k] = qk
    elapsed = time.perf_counter() - tic
    return _finish(robot, "clik", None, samples, q, elapsed)


def dls_step(jac: Array, err: Array) -> Array:
    """Damped least-squares step J^T (J J^T + lambda^2 I)^-1 err, lambda from sigma_min (see module)."""
    u, sigma, vt = np.linalg.svd(jac)
    smallest = sigma[-1]
    lam2 = 0.0 if smallest >= DLS_SIGMA else (1.0 - (smallest / DLS_SIGMA) ** 2) * DLS_LAMBDA**2
    step: Array = vt.T @ ((sigma / (sigma**2 + lam2)) * (u.T @ err))
    return step


def _pose_and_jacobian(q: Array, dh: DH) -> tuple[Array, Array]:
    return pose_and_jacobian_one(q.tolist(), dh)


def _pose_error_one(desired: Array, actual: Array) -> Array:
    """`pose_error` of one pose pair, without the batch machinery (small errors are the fast case)."""
    rel = desired[:3, :3] @ actual[:3, :3].T
    vee = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    sin2 = math.sqrt(vee @ vee)  # 2 sin(angle)
    cos = (rel[0, 0] + rel[1, 1] + rel[2, 2] - 1.0) / 2.0
    if cos < 0.0:  # beyond 90 deg: the general (robust) formula
        return pose_error(desired, actual)
    angle = math.atan2(sin2 / 2.0, cos)
    scale = 0.5 if sin2 < 1e-300 else angle / sin2
    return np.concatenate([scale * vee, desired[:3, 3] - actual[:3, 3]])


def _finish(
    robot: KR5,
    planner: str,
    criterion: str | None,
    samples: Samples,
    q: Array,
    elapsed: float,
    slot: NDArray[np.int_] | None = None,
    singular: Mask | None = None,
    task: str = "pose",
) -> Plan:
    """Attach the per-sample diagnostics to joint targets q (N, 6)."""
    if slot is None or singular is None:
        slot, singular = robot.classify(q)
    change = np.zeros(len(q), dtype=bool)
    change[1:] = slot[1:] != slot[:-1]
    dt = np.diff(samples.t)
    joint_speed = np.zeros_like(q)
    joint_speed[1:] = np.abs(np.diff(q, axis=0)) / np.where(dt > 0, dt, np.inf)[:, None]
    ratio = (joint_speed / robot.max_speed).max(axis=-1)
    reached = robot.fk(q)
    pos_error = np.linalg.norm(reached[:, :3, 3] - samples.pose[:, :3, 3], axis=-1)
    ori_error = rotation_angle(reached[:, :3, :3], samples.pose[:, :3, :3])
    return Plan(
        planner=planner,
        criterion=criterion,
        samples=samples,
        q=q,
        slot=slot,
        singular=singular,
        branch_change=change,
        within_limits=robot.within_limits(q),
        joint_speed=joint_speed,
        max_speed=np.array(robot.max_speed),
        speed_ratio=ratio,
        feasible=ratio <= 1.0,
        pos_error=pos_error,
        ori_error=ori_error,
        elapsed_s=elapsed,
        task=task,
    )
