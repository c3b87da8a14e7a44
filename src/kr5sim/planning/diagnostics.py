"""`Plan`: a planner's joint targets for path samples, with the per-sample diagnostics every planner
gets the same way (`finish`): the branch the configuration is on, singularity and branch-change
flags, joint limits, the joint speeds each step needs against the KR5's maximum speeds (infeasible
steps flagged, never hidden), the planner's own kinematic error, FK of its targets against the path,
and how close the arm comes to its joint limits and to a singularity (`Plan.margins`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from kr5sim.geometry import rotation_angle
from kr5sim.kinematics import BRANCH_LABELS, KR5, Tool, offset_tool
from kr5sim.planning.sampling import BLOCK, Samples, blocks

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]


# A joint this close to a limit [deg] is warned about. The paper's paths keep 19.9 deg or more (joint 5
# on the circle; joint 3 24.6 deg), `random_lines` starts 11.5 deg inside; 5 deg of joint 2 or 3 is
# about 80 mm at the TCP (a 0.9 m lever): room a controller's correction or a re-timed path still has.
NEAR_LIMIT_DEG = 5.0
"""A joint this close to a limit is warned about [deg]."""
# A smallest singular value of the 6x6 Jacobian (rows [angular; linear], so mixed units) below this is
# warned about. On the KR5 at `home` it is 0.44 sin(theta5) next to the wrist singularity (0.05 at
# |theta5| = 6.5 deg), 0.044 with the elbow 10 deg from stretched, 0.059 with the wrist centre 82 mm
# from axis 1; the paper's line stays at 0.32 or more, its circle at 0.26 or more. clik starts
# damping at 0.04 (`DLS_SIGMA`), just below.
NEAR_SINGULAR = 0.05
"""A smallest singular value of the 6x6 Jacobian below this is warned about [-] (mixed units: rows
[angular; linear])."""
# Between two samples (a plan: the servos follow the straight joint-space line between them) or two
# control ticks (a run: the logged physics steps between them), sigma_min is computed as well where
# it may fall below this, so a reported sigma_min below it is the smallest over every configuration
# checked, not only at the samples. "May fall" is `sigma_floor`: sigma_min changes by at most
# sum_i |dsigma/dq_i| |dq_i| along a joint motion (Weyl: a singular value moves by at most the
# Jacobian's change), so on a stretch from sigma a to sigma b with joint travel dq it stays above
# (a + b - slope . |dq|) / 2. A fixed threshold on the ends alone does not do: at the KR5's maximum
# speeds sigma_min can change by 6.7 per second (0.67 between two ticks at 10 Hz), so 0.2 at both ends
# says nothing at 10 Hz; the joints' own travel bounds it, at any rate and also where the measured arm
# is faster than its maximum speeds. 0.2 (4 x NEAR_SINGULAR) keeps the work small: the paper's line
# (0.32 or more) and circle (0.26 or more) have no stretch to refine at 25 Hz.
SIGMA_REFINE = 0.2
"""Where a bound on sigma_min between two samples or ticks is below this, it is computed at interpolated
configurations too [-]."""
SUBSTEPS = 16  # interpolated configurations per refined stretch of a plan (ends excluded: 15)


class Margins(TypedDict):
    """How close the arm comes to its joint limits and to a singularity (`Plan.margins`; the same keys
    are in a run's summary, from the measured angles).

    Attributes:
        joint_margin_deg: per joint, its smallest distance to its nearer limit [deg]; < 0 outside.
        joint_margin_t_s: per joint, when [s].
        joint_margin_side: per joint, which limit was the nearer then: "lower" or "upper" (DH theta's range).
        sigma_min: the smallest singular value of the 6x6 Jacobian over the plan (`SIGMA_REFINE`) [-].
        sigma_min_t_s: when [s].
    """

    joint_margin_deg: list[float]  # per joint, its smallest distance to its nearer limit [deg]; < 0 outside
    joint_margin_t_s: list[float]  # when [s]
    joint_margin_side: list[str]  # which limit was the nearer then: "lower" or "upper" (DH theta's range)
    sigma_min: float  # the smallest singular value of the 6x6 Jacobian over the plan (`SIGMA_REFINE`)
    sigma_min_t_s: float  # when [s]


class PlanSummary(Margins):
    """A plan's headline numbers (`Plan.summary`, the `summary` of `kr5sim plan --json`)."""

    path: str | None
    planner: str
    criterion: str | None
    task: str
    samples: int
    duration_s: float
    pos_err_max_mm: float
    pos_err_rms_mm: float
    pos_err_final_mm: float
    ori_err_max_deg: float
    ori_err_final_deg: float
    branch_changes: int
    singular_samples: int
    limit_violations: int
    infeasible_steps: int
    speed_ratio_max: float
    time_s: float
    tool_offset_m: float
    tool: dict[str, Any] | None  # `Tool.summary()`: name, b6_m, frame6, flange
    start_branch: str


@dataclass(frozen=True)
class Plan:
    """Joint targets for path samples, with per-sample diagnostics.

    Attributes:
        planner: the planner that made it (`PLANNERS`).
        criterion: the branch selection criterion (None for the Jacobian planners).
        samples: the path samples planned for.
        q: (N, 6) joint targets [rad].
        slot: (N,) IK branch slot of each configuration (`kr5sim.kinematics.ik.BRANCH_LABELS`), -1 if none.
        singular: (N,) the configuration is at a wrist, shoulder or elbow singularity (IK flags).
        branch_change: (N,) the branch differs from the previous sample's.
        within_limits: (N,) every joint is inside its range.
        joint_speed: (N, 6) |q_k - q_(k-1)| / (t_k - t_(k-1)) [rad/s]; 0 at sample 0.
        max_speed: (6,) the KR5's maximum joint speeds [rad/s] the steps are checked against.
        speed_ratio: (N,) the largest joint_speed / max_speed over the six joints.
        feasible: (N,) speed_ratio <= 1: the KR5 can make the step in its time.
        pos_error: (N,) |p(FK(q)) - p_desired| [m]: the planner's own kinematic error.
        ori_error: (N,) angle between FK(q)'s and the desired orientation [rad].
        sigma_min: (N,) the smallest singular value of the geometric Jacobian `KR5.jacobian(q)`.
        joint_limits: (6, 2) the lower and upper joint limits [rad] the margins are measured to.
        elapsed_s: wall time the planner took to compute q [s] (diagnostics excluded).
        task: "pose", or "position" for pinv's reduced task.
        tool: the robot's `Tool` (its TCP): the simulation puts its `ee` site there (`tool_offset`: its
            distance along axis 6 [m], the b6 of the summary's `tool_offset_m`).
        sigma_between: the smallest sigma_min at configurations interpolated between the samples
            (`sigma_interpolated`; inf where none was needed); `margins` takes it with the samples'
            (a plan whose q is replaced keeps the old one).
        sigma_between_t_s: when [s] (0 where none was needed).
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
    sigma_min: Array
    joint_limits: Array
    elapsed_s: float
    task: str = "pose"
    tool: Tool = field(default_factory=lambda: offset_tool(0.0))
    sigma_between: float = np.inf  # the smallest sigma_min at interpolated configurations (`finish`)
    sigma_between_t_s: float = 0.0  # when [s] (the interpolated time)

    @property
    def labels(self) -> list[str]:
        """Branch label per sample ("none" where the configuration matches no branch)."""
        return [BRANCH_LABELS[s] if s >= 0 else "none" for s in self.slot]

    @property
    def tool_offset(self) -> float:
        """The tool's TCP along axis 6 from the wrist centre [m] (b6 for an axial tool)."""
        return float(self.tool.frame6[2, 3])

    def planner_robot(self) -> KR5:
        """A new `KR5` with the tool it was planned for (each call its own: a controller may keep one)."""
        return KR5(tool=self.tool)

    def summary(self) -> PlanSummary:
        """The plan's headline numbers as JSON-ready values (errors in mm and deg)."""
        pos_mm = self.pos_error * 1e3
        return {
            "path": None if self.samples.path is None else self.samples.path.name,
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
            "tool_offset_m": self.tool_offset,
            "tool": self.tool.summary(),
            "start_branch": self.labels[0],
            **self.margins(),
        }

    def margins(self) -> Margins:
        """The summary's `joint_margin_deg`, `joint_margin_t_s`, `joint_margin_side`, `sigma_min` and
        `sigma_min_t_s`: each joint's closest approach to a limit and the arm's to a singularity."""
        t, lo, hi = self.samples.t, self.joint_limits[:, 0], self.joint_limits[:, 1]
        joints = np.arange(6)
        least, k = np.full(6, np.inf), np.zeros(6, dtype=np.intp)  # per joint, over the blocks so far
        for part in blocks(len(self.q)):
            margin = joint_margins(self.q[part], self.joint_limits)
            first = np.argmin(margin, axis=0)  # as argmin over all: the first smallest, or the first NaN
            value = margin[first, joints]
            better = (value < least) | (np.isnan(value) & ~np.isnan(least))
            least[better], k[better] = value[better], first[better] + part.start
        lower, upper = self.q[k, joints] - lo, hi - self.q[k, joints]
        k_sigma = int(np.argmin(self.sigma_min))
        sigma, sigma_t = float(self.sigma_min[k_sigma]), float(t[k_sigma])
        if self.sigma_between < sigma:
            sigma, sigma_t = self.sigma_between, self.sigma_between_t_s
        # Between two samples each joint moves on a straight line, monotonically: its distance to a
        # limit is smallest at one of the two ends, so the samples' margins are the whole plan's.
        return {
            "joint_margin_deg": np.degrees(least).tolist(),
            "joint_margin_t_s": t[k].tolist(),
            "joint_margin_side": ["lower" if a <= b else "upper" for a, b in zip(lower, upper, strict=True)],
            "sigma_min": sigma,
            "sigma_min_t_s": sigma_t,
        }


def finish(  # noqa: PLR0913  (the parts each planner hands over to make its Plan)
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
    """Attach the per-sample diagnostics to joint targets q (N, 6), in `blocks` of samples (FK,
    Jacobians and their SVD, and IK where the branches are not given, held for one block at a time)."""
    n = len(q)
    given = slot is not None and singular is not None
    if slot is None or singular is None:
        slot, singular = np.empty(n, dtype=np.int_), np.empty(n, dtype=bool)
    dt = np.diff(samples.t)
    joint_speed = np.zeros_like(q)
    np.subtract(q[1:], q[:-1], out=joint_speed[1:])
    np.abs(joint_speed, out=joint_speed)
    joint_speed[1:] /= np.where(dt > 0, dt, np.inf)[:, None]
    ratio, sigma_min, pos_error, ori_error = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for part in blocks(n):
        (reached, jac), desired = robot.fk_and_jacobian(q[part]), samples.pose[part]
        if not given:
            slot[part], singular[part] = robot.classify_fk(q[part], reached)
        ratio[part] = (joint_speed[part] / robot.max_speed).max(axis=-1)
        sigma_min[part] = smallest_of(jac)
        pos_error[part] = np.linalg.norm(reached[:, :3, 3] - desired[:, :3, 3], axis=-1)
        ori_error[part] = rotation_angle(reached[:, :3, :3], desired[:, :3, :3])
    change = np.zeros(n, dtype=bool)
    change[1:] = slot[1:] != slot[:-1]
    between, between_t = sigma_interpolated(robot, samples.t, q, sigma_min)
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
        feasible=ratio <= 1.0 + 1e-9,  # a move at exactly the limit (a 100 % PTP) is feasible
        pos_error=pos_error,
        ori_error=ori_error,
        sigma_min=sigma_min,
        joint_limits=np.array(robot.joint_limits),
        elapsed_s=elapsed,
        task=task,
        tool=robot.tool,
        sigma_between=between,
        sigma_between_t_s=between_t,
    )


def sigma_slopes(robot: KR5) -> Array:
    """A bound (6,) on |d sigma_min / d q_i| [1/rad] of the robot's Jacobian, per joint: twice the
    largest seen over 1024 seeded random configurations within the limits (a sampled bound, not a
    proof: 50000 configurations give at most 0, 0.98, 0.62, 0.29, 0.74, 0 for b6 = 0 to 0.3 m, within
    1.1 to 1.7 x the 1024's; axis 1 turns the whole Jacobian, and axis 6 too while the TCP is on it,
    which changes no singular value). Computed once per tool (50 ms)."""
    key = robot.tool.frame6.tobytes()
    if key not in _SLOPES:
        _SLOPES[key] = _slopes(robot)
    return _SLOPES[key]


_SLOPES: dict[bytes, Array] = {}  # `sigma_slopes` by the tool's frame6 (the only part of KR5 that varies)


def _slopes(robot: KR5) -> Array:
    """`sigma_slopes` by forward differences."""
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    q = np.random.default_rng(0).uniform(lo, hi, (1024, 6))
    base, step, slope = smallest_singular(robot, q), 1e-6, np.zeros(6)
    for i in range(6):
        moved = q.copy()
        moved[:, i] += step
        slope[i] = np.abs(smallest_singular(robot, moved) - base).max() / step
    out: Array = 2 * slope
    return out


def sigma_floor(robot: KR5, a: Array, b: Array, travel: Array) -> Array:
    """A lower bound (n,) on sigma_min along joint motions from sigma_min a (n,) to b (n,) with joint
    travel (n, 6) [rad] (each joint's path length): (a + b - slopes . travel) / 2 (`SIGMA_REFINE`).

    Args:
        robot: the arm
        a: sigma_min at the motions' starts (n,) [-]
        b: sigma_min at their ends (n,) [-]
        travel: each joint's path length (n, 6) [rad]
    """
    out: Array = (a + b - travel @ sigma_slopes(robot)) / 2
    return out


def sigma_interpolated(robot: KR5, t: Array, q: Array, sigma: Array) -> tuple[float, float]:
    """The smallest sigma_min (and its time [s], interpolated) at `SUBSTEPS` - 1 configurations on the
    straight joint-space line between consecutive samples q (N, 6) at t (N,) [s], on each stretch
    whose `sigma_floor` is below `SIGMA_REFINE` (inf, 0 where none is)."""
    if len(q) < 2:
        return np.inf, 0.0
    floor = sigma_floor(robot, sigma[:-1], sigma[1:], np.abs(np.diff(q, axis=0)))
    starts = np.flatnonzero(floor < SIGMA_REFINE)
    best, when = np.inf, 0.0
    s = np.arange(1, SUBSTEPS) / SUBSTEPS  # (S,) fractions of the stretch
    for first in range(0, len(starts), BLOCK // SUBSTEPS):
        k = starts[first : first + BLOCK // SUBSTEPS]
        between = q[k, None, :] + s[None, :, None] * (q[k + 1] - q[k])[:, None, :]  # (m, S, 6)
        values = smallest_singular(robot, between.reshape(-1, 6))
        j = int(np.argmin(values))
        if values[j] < best:
            i, f = divmod(j, len(s))
            best, when = float(values[j]), float(t[k[i]] + s[f] * (t[k[i] + 1] - t[k[i]]))
    return best, when


def smallest_singular(robot: KR5, q: Array) -> Array:
    """The smallest singular value (n,) of the 6x6 geometric Jacobian at joint angles q (n, 6) [rad]
    (a plan's and a run's `sigma_min`).

    Args:
        robot: the arm
        q: joint angles (n, 6) [rad]
    """
    return smallest_of(robot.jacobian(q))


def smallest_of(jac: Array) -> Array:
    """The smallest singular value (n,) of each Jacobian (n, 6, 6) (`smallest_singular`)."""
    out: Array = np.asarray(np.linalg.svd(jac, compute_uv=False)[:, -1], dtype=np.float64)
    return out


def joint_margins(q: Array, limits: Array) -> Array:
    """Each joint's distance to its nearer limit (n, 6) [rad] at joint angles q (n, 6), limits (6, 2):
    negative beyond it (a plan's and a run's `joint_margin_deg`, in radians).

    Args:
        q: joint angles (n, 6) [rad]
        limits: lower and upper joint limits (6, 2) [rad]
    """
    out: Array = np.minimum(q - limits[:, 0], limits[:, 1] - q)
    return out


def near_warnings(summary: Mapping[str, Any]) -> list[str]:
    """Warning lines for a plan's or a run's summary (`PlanSummary`, `RunSummary`): each joint that
    comes within `NEAR_LIMIT_DEG` of a limit (or goes beyond it), and a smallest singular value of the
    Jacobian below `NEAR_SINGULAR`. Keys that are missing (an older summary) give no line.

    Args:
        summary: a `PlanSummary` or `RunSummary` (its joint_margin_* [deg, s] and sigma_min keys)
    """
    lines = []
    margins: Sequence[float] = summary.get("joint_margin_deg") or []
    times: Sequence[float] = summary.get("joint_margin_t_s") or [float("nan")] * len(margins)
    sides: Sequence[str] = summary.get("joint_margin_side") or [""] * len(margins)
    for j, (margin, t, side) in enumerate(zip(margins, times, sides, strict=True), start=1):
        limit = f"its {side} limit" if side else "its limit"
        if margin < 0:
            lines.append(f"joint {j} goes {-margin:.1f} deg beyond {limit} at t = {t:.2f} s")
        elif margin < NEAR_LIMIT_DEG:
            lines.append(
                f"joint {j} comes within {margin:.1f} deg of {limit} at t = {t:.2f} s"
                f" (threshold {NEAR_LIMIT_DEG:g} deg)"
            )
    sigma = summary.get("sigma_min")
    if sigma is not None and sigma < NEAR_SINGULAR:
        when = summary.get("sigma_min_t_s")
        at = "" if when is None else f" at t = {when:.2f} s"
        lines.append(
            f"the arm passes near a singularity: smallest singular value {sigma:.3g}{at}"
            f" (threshold {NEAR_SINGULAR:g})"
        )
    return lines
