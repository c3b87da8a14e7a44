"""PTP moves (`kr5sim.planning.ptp`): synchronised rest-to-rest profiles within the limits, the
closed-form jerk-limited duration, the segment's poses and derivatives, the IK branch of a PTP to a
pose, and the acceleration limits' derivation from the MJCF."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pytest

from kr5sim import KR5
from kr5sim.errors import InputError, UnreachableError
from kr5sim.geometry import make_pose, matrix_to_rotvec
from kr5sim.kinematics import BRANCH_LABELS, load_mjmodel
from kr5sim.planning import ptp as ptp_module
from kr5sim.planning.ptp import JERK_RAMP, MAX_ACCEL, MAX_JERK, PTP, ptp, ptp_to_pose, ptp_trajectory

STEP = 0.002  # [s] the physics step
ROOT = Path(__file__).resolve().parents[1]
ROBOT = KR5()


def random_pairs(n: int, seed: int, margin: float = 0.05) -> list[tuple[np.ndarray, np.ndarray]]:
    """n (q_start, q_goal) pairs inside the joint limits, every joint moving at least 0.01 rad."""
    rng = np.random.default_rng(seed)
    lo, hi = ROBOT.joint_limits[:, 0] + margin, ROBOT.joint_limits[:, 1] - margin
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    while len(pairs) < n:
        q0, q1 = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if (np.abs(q1 - q0) >= 0.01).all():
            pairs.append((q0, q1))
    return pairs


def densely(traj: ptp_module.JointTrajectory, dt: float = 1e-3) -> tuple[np.ndarray, ...]:
    t = np.append(np.arange(0.0, traj.duration, dt), traj.duration)
    return (t, *traj.at(t))


@pytest.mark.parametrize("seed", range(6))
def test_all_axes_start_and_finish_together(seed: int) -> None:
    for q0, q1 in random_pairs(4, seed):
        traj = ptp_trajectory(q0, q1)
        t, q, qdot, qddot = densely(traj)
        np.testing.assert_allclose(q[0], q0, rtol=0, atol=1e-9)
        np.testing.assert_allclose(q[-1], q1, rtol=0, atol=1e-9)
        for k in (0, -1):  # at rest at both ends
            assert np.abs(qdot[k]).max() < 1e-9 and np.abs(qddot[k]).max() < 1e-9
        inside = (t >= STEP) & (t <= traj.duration - STEP)
        t_late = np.array([traj.duration - STEP])
        moving = np.concatenate([qdot[inside], traj.at(t_late)[1]]) * np.sign(q1 - q0)
        assert (moving > 0).all(), "every joint moves towards its goal until the last physics step"


def test_a_joint_that_does_not_move_stays() -> None:
    q0 = ROBOT.home
    q1 = q0 + np.array([0.8, 0.0, -0.3, 0.0, 0.0, 1.0])
    _, q, qdot, _ = densely(ptp_trajectory(q0, q1))
    for j in (1, 3, 4):
        assert np.abs(q[:, j] - q0[j]).max() == 0 and np.abs(qdot[:, j]).max() == 0


@pytest.mark.parametrize("override", [0.1, 0.5, 1.0])
def test_never_beyond_the_limits(override: float) -> None:
    speed, accel, jerk = ROBOT.max_speed * override, MAX_ACCEL * override**2, MAX_JERK * override**3
    peak = np.zeros(6)
    for q0, q1 in random_pairs(8, seed=11):
        traj = ptp_trajectory(q0, q1, override)
        np.testing.assert_allclose(traj.max_speed, speed)
        t, _, qdot, qddot = densely(traj)
        assert (np.abs(qdot) <= speed * (1 + 1e-9)).all()
        assert (np.abs(qddot) <= accel * (1 + 1e-9)).all()
        dt = np.diff(t)[:, None]
        assert (np.abs(np.diff(qddot, axis=0)) / dt <= jerk * (1 + 1e-6)).all()  # mean value theorem
        peak = np.maximum(peak, np.abs(qdot).max(axis=0) / speed)
    assert peak.max() > 0.99, "some axis reaches its speed limit (the profiles are time-optimal)"


def test_override_slows_the_move_down_in_time() -> None:
    q0, q1 = random_pairs(1, seed=3)[0]
    full = ptp_trajectory(q0, q1)
    for ov in (0.1, 0.5):
        slow = ptp_trajectory(q0, q1, ov)
        assert slow.duration > full.duration
        np.testing.assert_allclose(slow.duration, full.duration / ov, rtol=1e-9)
        t = np.linspace(0.0, full.duration, 50)
        np.testing.assert_allclose(slow.at(t / ov)[0], full.at(t)[0], rtol=0, atol=1e-9)


def closed_form_duration(d: float, v: float, a: float, j: float) -> float:
    """Textbook duration [s] of the time-optimal jerk-limited move over d [rad] from rest to rest
    (double S: seven phases, fewer where a or v is not reached)."""
    d = abs(d)
    t_to_v = a / j + v / a if v * j >= a * a else 2.0 * np.sqrt(v / j)  # rest to v [s]
    if d >= v * t_to_v:  # v reached: ramp up, cruise, ramp down
        return float(d / v + t_to_v)
    if d >= 2.0 * a**3 / j**2:  # a reached, v not: ramp-phase time solves a (T - a/j) T = d
        tj = a / j
        return float(tj + np.sqrt(tj * tj + 4.0 * d / a))
    return float(4.0 * (d / (2.0 * j)) ** (1.0 / 3.0))  # neither: four jerk phases


@pytest.mark.parametrize("axis", range(6))
@pytest.mark.parametrize("distance", [0.02, 0.25, 0.6, 1.5])
def test_single_axis_duration_is_the_closed_form(axis: int, distance: float) -> None:
    q0 = ROBOT.home.copy()
    q1 = q0.copy()
    q1[axis] += distance
    traj = ptp_trajectory(q0, q1)
    v, a, j = ROBOT.max_speed[axis], MAX_ACCEL[axis], MAX_JERK[axis]
    assert abs(traj.duration - closed_form_duration(distance, v, a, j)) < 1e-6


@pytest.mark.parametrize(
    ("distance", "v", "a", "j"),
    [(0.01, 1.0, 10.0, 50.0), (2.0, 1.0, 10.0, 50.0), (0.5, 3.0, 5.0, 500.0), (0.05, 3.0, 5.0, 500.0)],
)
def test_closed_form_in_every_regime(distance: float, v: float, a: float, j: float) -> None:
    """Limits that reach v without a (v j < a^2), and a without v."""
    q0 = ROBOT.home.copy()
    q1 = q0 + np.array([distance, 0.0, 0.0, 0.0, 0.0, 0.0])
    traj = ptp_trajectory(q0, q1, max_speed=v, max_accel=a, max_jerk=j)
    assert abs(traj.duration - closed_form_duration(distance, v, a, j)) < 1e-6


def test_at_is_ruckigs_trajectory() -> None:
    for q0, q1 in random_pairs(5, seed=5):
        traj = ptp_trajectory(q0, q1, 0.7)
        ref = ptp_module._solve(q0, q1, traj.max_speed, traj.max_accel, traj.max_jerk, ROBOT.joint_limits)
        t = np.random.default_rng(0).uniform(0.0, traj.duration, 200)
        mine = np.stack(traj.at(t), axis=1)
        theirs = np.array([ref.at_time(float(x)) for x in t])
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)
    q, qdot, _ = traj.at(np.array([-1.0, traj.duration + 1.0]))
    np.testing.assert_allclose(q, [q0, q1], atol=1e-12)
    assert np.abs(qdot).max() < 1e-12


@pytest.mark.parametrize("tool", [None, "torch"])
def test_segment_poses_and_derivatives(tool: str | None) -> None:
    robot = KR5(tool=tool)
    q0, q1 = random_pairs(1, seed=8)[0]
    seg = ptp(robot, q0, q1, override=0.8)
    assert seg.timed and seg.length == seg.duration == seg.trajectory.duration
    np.testing.assert_allclose(seg.start, robot.fk(q0), atol=1e-12)
    np.testing.assert_allclose(seg.end, robot.fk(q1), atol=1e-12)
    h = 1e-5
    s = np.linspace(h, seg.duration - h, 97)
    poses, tangents, rates = seg.evaluate(s)
    np.testing.assert_allclose(poses, robot.fk(seg.trajectory.at(s)[0]), atol=1e-12)
    after, before = seg.evaluate(s + h)[0], seg.evaluate(s - h)[0]
    velocity = (after[:, :3, 3] - before[:, :3, 3]) / (2 * h)
    omega = matrix_to_rotvec(after[:, :3, :3] @ np.swapaxes(before[:, :3, :3], 1, 2)) / (2 * h)
    np.testing.assert_allclose(tangents, velocity, rtol=0, atol=1e-6)
    np.testing.assert_allclose(rates, omega, rtol=0, atol=1e-6)
    assert np.abs(tangents).max() > 0.1  # the test means something: the TCP moves


def _reachable_target(seed: int, fewer_than: int = 9) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A pose (4, 4) from a random configuration and its usable branches (fewer than `fewer_than`)."""
    rng = np.random.default_rng(seed)
    lo, hi = ROBOT.joint_limits[:, 0], ROBOT.joint_limits[:, 1]
    while True:
        target = ROBOT.fk(rng.uniform(lo, hi))
        solutions = ROBOT.solutions(target, q_ref=ROBOT.home)
        if len(solutions) < fewer_than:
            return target, solutions


def test_ptp_to_pose_nearest_and_named_branches() -> None:
    q0 = ROBOT.home
    for seed in range(4):
        target, solutions = _reachable_target(seed)
        seg = ptp_to_pose(ROBOT, q0, target)
        np.testing.assert_allclose(seg.end, target, rtol=0, atol=1e-9)
        q_end = seg.trajectory.at(np.array([seg.duration]))[0][0]
        np.testing.assert_allclose(ROBOT.fk(q_end), target, rtol=0, atol=1e-9)
        nearest = min(solutions, key=lambda k: float(np.sum((solutions[k] - q0) ** 2)))
        np.testing.assert_allclose(seg.trajectory.q_goal, solutions[nearest], atol=1e-12)
        for label, q in solutions.items():
            named = ptp_to_pose(ROBOT, q0, target, branch=label, override=0.5)
            np.testing.assert_allclose(named.trajectory.q_goal, q, atol=1e-12)
            np.testing.assert_allclose(named.end, target, rtol=0, atol=1e-9)
            assert BRANCH_LABELS[ROBOT.classify(named.trajectory.q_goal)[0][0]] == label
        best = ptp_to_pose(ROBOT, q0, target, branch="manipulability").trajectory.q_goal
        assert ROBOT.manipulability(best) >= max(ROBOT.manipulability(q) for q in solutions.values()) - 1e-12


def test_ptp_to_pose_refuses() -> None:
    target, solutions = _reachable_target(seed=1, fewer_than=8)
    missing = next(label for label in BRANCH_LABELS if label not in solutions)
    with pytest.raises(UnreachableError, match=f"branch {missing}"):
        ptp_to_pose(ROBOT, ROBOT.home, target, branch=missing)
    far = make_pose([5.0, 0.0, 1.0], np.eye(3))
    with pytest.raises(UnreachableError, match="outside the reachable shell"):
        ptp_to_pose(ROBOT, ROBOT.home, far)
    with pytest.raises(InputError) as info:
        ptp_to_pose(ROBOT, ROBOT.home, target, branch="elbow-up")
    assert info.value.arg == "branch"


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"q_start": np.zeros(5)}, "q_start"),
        ({"q_goal": [0, 1, 0, 0, np.nan, 0]}, "q_goal"),
        ({"q_goal": [0, 1, 0, 0, 3.0, 0]}, "q_goal"),  # theta5 beyond 130 deg
        ({"q_goal": ROBOT.home}, "q_goal"),  # no move
        ({"override": 0.0}, "override"),
        ({"override": 1.5}, "override"),
        ({"override": float("nan")}, "override"),
        ({"max_speed": -1.0}, "max_speed"),
        ({"max_accel": np.zeros(6)}, "max_accel"),
        ({"max_jerk": [1.0, 2.0]}, "max_jerk"),
        ({"max_jerk": "fast"}, "max_jerk"),
    ],
)
def test_refuses_bad_input(kwargs: dict[str, object], arg: str) -> None:
    args: dict[str, object] = {"q_start": ROBOT.home, "q_goal": ROBOT.home + 0.1, **kwargs}
    with pytest.raises(InputError) as info:
        ptp_trajectory(**args)  # type: ignore[arg-type]
    assert info.value.arg == arg


def test_segment_refuses_a_non_trajectory() -> None:
    with pytest.raises(InputError):
        PTP("not a trajectory", ROBOT)  # type: ignore[arg-type]


def _load_script() -> object:
    spec = importlib.util.spec_from_file_location("kr5_accel_limits", ROOT / "benchmarks/kr5_accel_limits.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_limits_are_the_mujoco_derivation() -> None:
    """a_i = 0.5 (tau_i - |g_i|) / M_ii at home, rounded down to 3 significant figures; j = a / ramp."""
    model = load_mjmodel()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    m_ii = np.empty(6)
    for i in range(6):  # M's diagonal by M e_i
        column = np.zeros(6)
        mujoco.mj_mulM(model, data, column, np.eye(6)[i])
        m_ii[i] = column[i]
    assert (model.dof_armature > 0).all()  # included in M
    tau = np.array([764, 764, 188, 31.4, 19.6, 11.8])
    np.testing.assert_array_equal(model.jnt_actfrcrange[:, 1], tau)
    derived = 0.5 * (tau - np.abs(data.qfrc_gravcomp)) / m_ii
    unit = 10.0 ** (np.floor(np.log10(derived)) - 2)  # one in the third significant figure
    assert (derived >= MAX_ACCEL).all() and (derived - MAX_ACCEL < unit).all()
    script = _load_script()
    np.testing.assert_allclose(script.derive()["accel"], derived, rtol=1e-12)  # type: ignore[attr-defined]
    np.testing.assert_array_equal(script.round_down(derived), MAX_ACCEL)  # type: ignore[attr-defined]
    assert script.RAMP == JERK_RAMP  # type: ignore[attr-defined]
    np.testing.assert_allclose(MAX_JERK, MAX_ACCEL / JERK_RAMP)
    np.testing.assert_allclose(np.degrees(ROBOT.max_speed), [154, 154, 228, 343, 384, 721])
