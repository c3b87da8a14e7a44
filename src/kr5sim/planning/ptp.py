"""PTP moves: joint-space point-to-point from rest to rest, the industrial default beside LIN and CIRC.

`ptp_trajectory` plans the move with ruckig (offline, jerk-limited, time-optimal): all six axes start
and stop together (time synchronisation: the slowest axis's time-optimal profile sets the duration,
the others are planned to arrive at the same time), within each axis's speed, acceleration and jerk
limits scaled by a pendant-like override. `PTP` is the move as a path segment: its parameter s is the
time in the move [s] (`timed = True`), so a `CartesianPath` can chain it between lines and circles.

Limits (per axis A1..A6):
- speed: `KR5.max_speed`, the KUKA data sheet's 154 154 228 343 384 721 deg/s (the MJCF's
  `max_joint_speed_deg_s`).
- acceleration: the design has none, so derived from the drives (benchmarks/kr5_accel_limits.py):
  a_i = 0.5 (tau_i - |g_i|) / M_ii, at the `home` keyframe, tau_i the joint's drive limit (MJCF
  `actuatorfrcrange`: 764 764 188 31.4 19.6 11.8 N m, shared with the gravity compensation), g_i the
  gravity torque there (0 43.4 43.4 0 0.93 0 N m), M_ii the joint-space inertia's diagonal, armature
  included (8.25 22.9 4.26 0.120 0.114 0.101 kg m^2). The factor 0.5 leaves half the margin to the
  axes' coupling, Coriolis terms, other poses and the servo. Rounded down to 3 significant figures.
- jerk: a_i / JERK_RAMP, the acceleration built up in 0.05 s.
Within the drives (`within_drives`): given the run's inverse dynamics (tool, load, the controller's
model), each move is slowed, per move, by the largest extra time scale sigma <= 1 (speed x sigma,
acceleration x sigma^2, jerk x sigma^3: the same joint path) whose torque along it stays within
`TORQUE_SHARE` of every drive's limit, as a KRC's dynamic model slows its moves. The torque at scale
sigma is exact from one evaluation: tau = g(q) + sigma d(q, qdot) + sigma^2 (M qddot + C(q, qdot)),
d the joints' damping.
Override (KUKA's program override $OV_PRO): speed x override, acceleration x override^2, jerk x
override^3, so a move at override k is the full-speed move slowed down in time by 1/k, its joint path
unchanged and its duration / k.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import real
from kr5sim.errors import InputError, UnreachableError
from kr5sim.geometry import as_array, describe_pose
from kr5sim.kinematics import BRANCH_LABELS, CRITERIA, KR5

Array = NDArray[np.float64]

MAX_ACCEL = np.array([46.2, 15.7, 16.9, 130.0, 81.7, 58.4])  # [rad/s^2], see the module docstring
"""The PTP moves' joint acceleration limits (6,) [rad/s^2] (see the module docstring)."""
JERK_RAMP = 0.05  # [s] time for the jerk limit to build the full acceleration
MAX_JERK = MAX_ACCEL / JERK_RAMP  # [rad/s^3]
"""The PTP moves' joint jerk limits (6,) [rad/s^3]: MAX_ACCEL built up in 0.05 s."""
BRANCHES = ("nearest", *BRANCH_LABELS, *CRITERIA)  # what ptp_to_pose's `branch` may name
TORQUE_SHARE = 0.9  # the share of each drive's limit a planned motion may ask (the rest: the servo's
"""The share of each drive's torque limit a planned motion may ask [-] (the rest: the servo's feedback,
interpolation between ticks, friction and model error)."""
# feedback, interpolation between control ticks, friction and model error on a realistic plant)
TORQUE_STEP = 2e-3  # [s] the sampling of a move's torque (plus every jerk phase's start)
SCALE_TOL = 1e-4  # the bisection's tolerance on the time scale sigma
Dynamics = Callable[[Array, Array, Array], Array]  # tau (n, 6) [N m] of q, qdot, qddot (n, 6)


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """A planned PTP move: q_start and q_goal (6,) [rad], duration [s], the limits it was planned
    under (override applied): max_speed [rad/s], max_accel [rad/s^2], max_jerk [rad/s^3] (6,), and
    ruckig's jerk phases, evaluated exactly by `at`.

    Attributes:
        q_start: (6,) the start configuration [rad].
        q_goal: (6,) the goal configuration [rad].
        duration: the move's duration [s].
        override: the speed override it was planned under, in (0, 1] [-].
        max_speed: (6,) the speed limits, override applied [rad/s].
        max_accel: (6,) the acceleration limits, override applied [rad/s^2].
        max_jerk: (6,) the jerk limits, override applied [rad/s^3].
        phases: (6, 8, 5) per axis and jerk phase: [t_begin [s], q [rad], qdot [rad/s], qddot [rad/s^2],
            jerk [rad/s^3]].
        drive_scale: the extra time scale sigma `within_drives` slowed it by (1: none) [-].
    """

    q_start: Array
    q_goal: Array
    duration: float
    override: float
    max_speed: Array
    max_accel: Array
    max_jerk: Array
    phases: Array = field(repr=False)  # (6, 8, 5): per axis and phase [t_begin, q, qdot, qddot, jerk]
    drive_scale: float = 1.0  # the extra time scale sigma `within_drives` slowed it by (1: none)

    def at(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """q [rad], qdot [rad/s], qddot [rad/s^2], each (n, 6), at times t (n,) [s], clipped to
        [0, duration] (at rest before and after).

        Args:
            t: times (n,) [s]

        Raises:
            InputError: `t` not finite or not one-dimensional.
        """
        times = np.asarray(t, dtype=np.float64)
        if times.ndim != 1 or not np.isfinite(times).all():
            raise InputError(f"must be finite times of shape (n,), got shape {times.shape}", arg="t")
        tc = np.clip(times, 0.0, self.duration)[:, None]  # (n, 1)
        begins = self.phases[:, :, 0]  # (6, 8)
        k = (tc[:, :, None] >= begins[None, :, 1:]).sum(axis=-1)  # (n, 6): the phase each axis is in
        ph = self.phases[np.arange(6), k]  # (n, 6, 5)
        dt = tc - ph[..., 0]
        q0, v0, a0, jerk = ph[..., 1], ph[..., 2], ph[..., 3], ph[..., 4]
        q = q0 + dt * (v0 + dt * (a0 / 2.0 + dt * jerk / 6.0))  # ruckig's own integration
        qdot = v0 + dt * (a0 + dt * jerk / 2.0)
        return q, qdot, a0 + dt * jerk


def _vector(value: ArrayLike, name: str) -> Array:
    """Six finite numbers, else InputError naming `name`."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"must be 6 numbers, got {value!r}", arg=name) from None
    if arr.shape != (6,):
        raise InputError(f"must be 6 numbers (one per joint), got shape {arr.shape}", arg=name)
    if not np.isfinite(arr).all():
        raise InputError(f"contains NaN or inf: {arr.tolist()}", arg=name)
    return arr


def axis_limits(value: ArrayLike | None, default: ArrayLike, name: str) -> Array:
    """A per-axis limit (6,), finite and > 0 (a single number is used for all); None is `default`."""
    if value is None:
        return np.array(default, dtype=np.float64)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"must be 6 numbers or one, got {value!r}", arg=name) from None
    out = _vector(np.full(6, arr.item()) if arr.size == 1 else arr, name)
    if not (out > 0).all():
        raise InputError(f"must be > 0 on every axis, got {out.tolist()}", arg=name)
    return out


def _ruckig() -> Any:
    """The ruckig module, imported on first use: an optional dependency, needed by PTP moves only."""
    try:
        import ruckig  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        raise ImportError(
            "PTP moves need ruckig (the jerk-limited trajectory generator): pip install 'kr5sim[motion]'"
        ) from None
    return ruckig


def _solve(q_start: Array, q_goal: Array, speed: Array, accel: Array, jerk: Array, limits: Array) -> Any:
    """ruckig's offline time-synchronised rest-to-rest trajectory (a ruckig.Trajectory)."""
    ruckig = _ruckig()
    inp = ruckig.InputParameter(6)
    inp.current_position, inp.target_position = q_start.tolist(), q_goal.tolist()
    inp.current_velocity = inp.current_acceleration = [0.0] * 6
    inp.target_velocity = inp.target_acceleration = [0.0] * 6
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = speed.tolist(), accel.tolist(), jerk.tolist()
    inp.min_position, inp.max_position = limits[:, 0].tolist(), limits[:, 1].tolist()  # a guard
    inp.synchronization = ruckig.Synchronization.Time
    traj = ruckig.Trajectory(6)
    result = ruckig.Ruckig(6).calculate(inp, traj)
    if result != ruckig.Result.Working:
        raise InputError(f"ruckig cannot plan this move ({result})", arg="q_goal")
    return traj


def _phases(traj: Any) -> Array:
    """ruckig's per-axis profiles as (6, 8, 5) [t_begin, q, qdot, qddot, jerk]: seven jerk phases,
    then the rest at the end (jerk 0)."""
    out = np.zeros((6, 8, 5))
    for i, prof in enumerate(traj.profiles[0]):
        if prof.brake.duration > 0 or prof.accel.duration > 0:  # never from rest inside the limits
            raise InputError("ruckig planned a braking phase; a PTP starts at rest", arg="q_start")
        out[i, 1:, 0] = np.cumsum(prof.t)
        out[i, :, 1], out[i, :, 2], out[i, :, 3] = prof.p, prof.v, prof.a
        out[i, :7, 4] = prof.j
    return out


def ptp_trajectory(
    q_start: ArrayLike,
    q_goal: ArrayLike,
    override: float = 1.0,
    max_speed: ArrayLike | None = None,
    max_accel: ArrayLike | None = None,
    max_jerk: ArrayLike | None = None,
    robot: KR5 | None = None,
) -> JointTrajectory:
    """The time-optimal jerk-limited PTP move from q_start to q_goal (6,) [rad], at rest at both ends.

    Args:
        q_start: the start configuration (6,) [rad]
        q_goal: the goal configuration (6,) [rad]
        override: in (0, 1]: speed x override, acceleration x override^2, jerk x override^3 [-].
        max_speed: per-axis speed limits (6,) or one number [rad/s]; None: the robot's `max_speed`.
        max_accel: per-axis acceleration limits (6,) or one number [rad/s^2]; None: MAX_ACCEL.
        max_jerk: per-axis jerk limits (6,) or one number [rad/s^3]; None: MAX_JERK.
        robot: whose joint limits both ends must lie inside (default `KR5()`).
    """
    robot = KR5() if robot is None else robot
    ov = real(override, "override")
    if not 0.0 < ov <= 1.0:
        raise InputError(f"must be in (0, 1] (a fraction of full speed), got {ov:g}", arg="override")
    q0 = robot.check_configuration(_vector(q_start, "q_start"), "q_start")
    q1 = robot.check_configuration(_vector(q_goal, "q_goal"), "q_goal")
    if np.array_equal(q0, q1):
        raise InputError("equals q_start: a PTP move must move at least one joint", arg="q_goal")
    speed = axis_limits(max_speed, robot.max_speed, "max_speed") * ov
    accel = axis_limits(max_accel, MAX_ACCEL, "max_accel") * ov**2
    jerk = axis_limits(max_jerk, MAX_JERK, "max_jerk") * ov**3
    return _frozen_trajectory(q0, q1, speed, accel, jerk, ov, robot, 1.0)


def _frozen_trajectory(
    q0: Array, q1: Array, speed: Array, accel: Array, jerk: Array, override: float, robot: KR5, scale: float
) -> JointTrajectory:
    """ruckig's move under these limits as a read-only JointTrajectory."""
    traj = _solve(q0, q1, speed, accel, jerk, robot.joint_limits)
    arrays = [np.array(x) for x in (q0, q1, speed, accel, jerk, _phases(traj))]
    for arr in arrays:
        arr.flags.writeable = False
    q0, q1, speed, accel, jerk, phases = arrays
    return JointTrajectory(q0, q1, float(traj.duration), override, speed, accel, jerk, phases, scale)


def torque_terms(traj: JointTrajectory, dynamics: Dynamics) -> tuple[Array, Array, Array]:
    """The move's torque [N m] split by how it scales in time, each (n, 6) at every `TORQUE_STEP` and
    jerk phase's start: gravity g (sigma^0), damping d (sigma^1), inertia and Coriolis (sigma^2)."""
    t = np.unique(np.concatenate([np.arange(0.0, traj.duration, TORQUE_STEP), traj.phases[:, :, 0].ravel()]))
    q, qd, qdd = traj.at(t[t <= traj.duration])
    zero = np.zeros_like(q)
    g = dynamics(q, zero, zero)
    once = dynamics(q, qd, zero) - g  # C(qd) + d(qd), C quadratic and d linear in qd
    twice = dynamics(q, 2.0 * qd, zero) - g
    damping = 2.0 * once - 0.5 * twice
    return g, damping, dynamics(q, zero, qdd) - g + once - damping


def peak_ratio(terms: tuple[Array, Array, Array], limit: Array, scale: float = 1.0) -> Array:
    """(6,) each joint's peak |torque| over its limit [N m] along a move slowed by `scale` (terms:
    `torque_terms`)."""
    g, damping, quadratic = terms
    out: Array = (np.abs(g + scale * damping + scale**2 * quadratic) / limit).max(axis=0)
    return out


def within_drives(
    traj: JointTrajectory,
    dynamics: Dynamics,
    limit: ArrayLike,
    share: float = TORQUE_SHARE,
    robot: KR5 | None = None,
) -> JointTrajectory:
    """`traj` slowed (speed x sigma, acceleration x sigma^2, jerk x sigma^3) by the largest sigma <= 1
    whose torque (`dynamics`, [N m]) stays within `share` of each drive's `limit` (6,) [N m] (the
    override stays applied under it); `traj` itself if it is within already. `robot`: whose joint
    limits guard the move (default `KR5()`).

    Args:
        traj: the move
        dynamics: inverse dynamics tau(q, qdot, qddot) (n, 6) [N m]
        limit: the drives' torque limits (6,) [N m]
        share: the share of `limit` a move may ask [-]
        robot: whose joint limits guard the move; None: `KR5()`

    Raises:
        InputError: even at rest the load needs more (gravity alone over the share).
    """
    tau_max = _vector(limit, "limit")
    terms = torque_terms(traj, dynamics)
    if peak_ratio(terms, tau_max).max() <= share:
        return traj
    static = peak_ratio(terms, tau_max, 0.0)
    if static.max() >= share:
        j = int(np.argmax(static))
        raise InputError(
            f"holding the arm along this move needs {100 * static[j]:.0f} % of joint {j + 1}'s drive"
            f" ({tau_max[j]:g} N m), over the {100 * share:.0f} % a move may ask: lighten the load",
            arg="payload",
        )
    low, high = 0.0, 1.0
    while high - low > SCALE_TOL:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if peak_ratio(terms, tau_max, mid).max() <= share else (low, mid)
    speed, accel, jerk = traj.max_speed * low, traj.max_accel * low**2, traj.max_jerk * low**3
    return _frozen_trajectory(
        traj.q_start, traj.q_goal, speed, accel, jerk, traj.override, robot or KR5(), low * traj.drive_scale
    )


def moves_within_drives(path: Any, dynamics: Dynamics, limit: ArrayLike, share: float = TORQUE_SHARE) -> Any:
    """A path (`CartesianPath`) with each PTP move `within_drives` (its lines and circles as they are).

    Args:
        path: the path
        dynamics: inverse dynamics tau(q, qdot, qddot) (n, 6) [N m]
        limit: the drives' torque limits (6,) [N m]
        share: the share of `limit` a move may ask [-]
    """
    segments = [
        PTP(within_drives(seg.trajectory, dynamics, limit, share, seg.robot), seg.robot)
        if isinstance(seg, PTP)
        else seg
        for seg in path.segments
    ]
    return dataclasses.replace(path, segments=tuple(segments))


@dataclass(frozen=True, eq=False)
class PTP:
    """A PTP move as a path segment, travelled in its own time: s is the time in the move [s].

    Attributes:
        trajectory: the `JointTrajectory`.
        robot: the `KR5` whose TCP it moves.
        start: (4, 4) TCP pose at q_start [m].
        end: (4, 4) TCP pose at q_goal [m].
        timed: True: s is the time in the move (`length` and `duration` are its duration [s]).
    """

    trajectory: JointTrajectory
    robot: KR5
    start: Array = field(init=False)
    end: Array = field(init=False)
    timed: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not isinstance(self.trajectory, JointTrajectory):
            raise InputError("must be a JointTrajectory (from ptp_trajectory)", arg="trajectory")
        if not isinstance(self.robot, KR5):
            raise InputError("must be a KR5", arg="robot")
        object.__setattr__(self, "start", self.robot.fk(self.trajectory.q_start))
        object.__setattr__(self, "end", self.robot.fk(self.trajectory.q_goal))

    @property
    def duration(self) -> float:
        """The move's duration [s]."""
        return self.trajectory.duration

    @property
    def length(self) -> float:
        """The range of s: the duration [s]."""
        return self.trajectory.duration

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        """TCP poses (n, 4, 4) [m], velocities dp/ds (n, 3) [m/s] and angular velocities dw/ds (n, 3)
        [rad/s] at times s (n,) [s] in the move.

        Args:
            s: times in the move (n,) [s]
        """
        q, qdot, _ = self.trajectory.at(s)
        twist = np.einsum("nij,nj->ni", self.robot.jacobian(q), qdot)  # rows [angular; linear]
        return self.robot.fk(q), twist[:, 3:], twist[:, :3]


def ptp(robot: KR5, q_start: ArrayLike, q_goal: ArrayLike, override: float = 1.0) -> PTP:
    """The PTP segment from q_start to q_goal (6,) [rad] under the default limits and `override`."""
    return PTP(ptp_trajectory(q_start, q_goal, override, robot=robot), robot)


def ptp_to_pose(
    robot: KR5, q_start: ArrayLike, pose: ArrayLike, branch: str = "nearest", override: float = 1.0
) -> PTP:
    """The PTP segment from q_start (6,) [rad] to the IK solution of `pose` (4, 4) [m] on `branch`.

    branch: a label of `kr5sim.kinematics.BRANCH_LABELS`; "nearest" (the solution nearest q_start by
    the `all` criterion, the sum of squared joint changes); or a criterion of
    `kr5sim.kinematics.CRITERIA` from q_start (`manipulability`: the branch of largest |det J|).

    Args:
        robot: the arm
        q_start: the start configuration (6,) [rad]
        pose: the goal pose (4, 4) [m]
        branch: a branch label, "nearest" or a criterion (see above)
        override: the speed override, in (0, 1] [-]

    Raises:
        UnreachableError: the pose, or that branch of it, has no solution inside the limits.
    """
    if not isinstance(branch, str) or branch not in BRANCHES:
        raise InputError(f"unknown branch {branch!r}; choose one of {', '.join(BRANCHES)}", arg="branch")
    q0 = robot.check_configuration(_vector(q_start, "q_start"), "q_start")
    target = as_array(pose, (4, 4), "pose")
    if target.shape != (4, 4):
        raise InputError(f"must be one (4, 4) pose, got shape {target.shape}", arg="pose")
    solutions = robot.solutions(target, q_ref=q0)  # UnreachableError if no branch is usable
    if branch in BRANCH_LABELS:
        if branch not in solutions:
            raise _missing_branch(robot, target, q0, branch, solutions)
        q_goal = solutions[branch]
    elif branch == "manipulability":
        best = max(solutions, key=lambda label: float(robot.manipulability(solutions[label])))
        q_goal = solutions[best]
    else:
        criterion = "all" if branch == "nearest" else branch
        q_goal = robot.follow(target[None], q_start=q0, criterion=criterion).q[0]
    return ptp(robot, q0, q_goal, override)


def _missing_branch(
    robot: KR5, target: Array, q0: Array, branch: str, solutions: dict[str, Array]
) -> UnreachableError:
    """Why `branch` of a reachable pose is not usable, naming the branches that are."""
    res = robot.ik(target, q0)
    slot = BRANCH_LABELS.index(branch)
    if not res.exists[slot]:
        why = "does not exist for it"
    else:
        joints = ", ".join(str(j + 1) for j in np.flatnonzero(res.violations[slot]))
        why = f"leaves the joint limits (joints {joints})"
    return UnreachableError(
        f"branch {branch} {why}; usable branches: {', '.join(solutions)}",
        pose=target,
        pose_text=describe_pose(target),
    )
