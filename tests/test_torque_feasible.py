"""Torque-feasible timing and PTP moves within the drives."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import kr5sim
from kr5sim import RunConfig
from kr5sim.app.cli import main
from kr5sim.errors import CollisionError, ContactError
from kr5sim.experiment.pipeline import prepare, torque_summary
from kr5sim.kinematics import KR5
from kr5sim.planning import CartesianPath, feasible, load_path, retime
from kr5sim.planning.ptp import (
    PTP,
    TORQUE_SHARE,
    peak_ratio,
    ptp,
    ptp_trajectory,
    torque_terms,
    within_drives,
)
from kr5sim.planning.retiming import torque_ratio
from kr5sim.sim import inverse_dynamics, make_payload

ROBOT = KR5()
CELL = Path(__file__).parents[1] / "examples" / "pick_and_place.toml"


def _random_moves(count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lim = ROBOT.joint_limits
    return [(rng.uniform(lim[:, 0], lim[:, 1]), rng.uniform(lim[:, 0], lim[:, 1])) for _ in range(count)]


def test_inverse_dynamics_holds_gravity_and_ignores_the_floor() -> None:
    """At the all-zero configuration (inside the floor) the torque is gravity's alone, no contact force."""
    f = inverse_dynamics()
    zero = np.zeros(6)
    tau = f(zero, zero, zero)
    assert np.abs(tau).max() < 400.0  # gravity on A2, not a contact's thousands of N m
    assert tau[1] == pytest.approx(f(np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6)))[1, 1])


def test_servo_inertia_follows_the_rate() -> None:
    """The servo's answer to the ticks' velocity steps is kv / rate per rad/s^2, none for hold."""
    fast, slow, held = (
        inverse_dynamics(rate=50.0),
        inverse_dynamics(rate=25.0),
        inverse_dynamics(rate=50.0, interp="hold"),
    )
    assert np.allclose(slow.servo_inertia, 2.0 * fast.servo_inertia)
    assert (held.servo_inertia == 0.0).all()
    q, accel = ROBOT.home, np.full(6, 1.0)
    extra = fast(q, np.zeros(6), accel) - inverse_dynamics()(q, np.zeros(6), accel)
    assert np.allclose(extra, fast.servo_inertia)


def test_within_drives_keeps_the_move_and_its_peak_at_the_share() -> None:
    """A move over the drives is slowed to 90 % of its worst drive, keeping its ends."""
    f = inverse_dynamics()
    q0, q1 = np.array([-2.0, 0.3, 0.5, 2.0, 1.5, -3.0]), np.array([2.0, -0.5, 1.2, -2.0, -1.5, 3.0])
    move = ptp_trajectory(q0, q1, robot=ROBOT)
    assert peak_ratio(torque_terms(move, f), f.force_limit).max() > 1.0
    slowed = within_drives(move, f, f.force_limit, robot=ROBOT)
    assert slowed.drive_scale < 1.0
    assert np.array_equal(slowed.q_goal, move.q_goal)
    assert slowed.duration > move.duration
    assert peak_ratio(torque_terms(slowed, f), f.force_limit).max() == pytest.approx(TORQUE_SHARE, abs=2e-3)


def test_within_drives_leaves_a_gentle_move() -> None:
    """A move within the drives already comes back as it was."""
    f = inverse_dynamics()
    move = ptp_trajectory([0, 0.5, 0, 0, 0.5, 0], [0.1, 0.5, 0, 0, 0.5, 0], 0.2, robot=ROBOT)
    assert within_drives(move, f, f.force_limit, robot=ROBOT) is move


@pytest.mark.slow
def test_fifty_random_moves_within_the_share() -> None:
    """Over 50 seeded random PTP moves at 100 %, every fitted move asks at most 90 % of a drive."""
    f = inverse_dynamics(rate=50.0)
    before, after = [], []
    for q0, q1 in _random_moves(50, 0):
        move = ptp_trajectory(q0, q1, robot=ROBOT)
        before.append(peak_ratio(torque_terms(move, f), f.force_limit).max())
        after.append(
            peak_ratio(
                torque_terms(within_drives(move, f, f.force_limit, robot=ROBOT), f), f.force_limit
            ).max()
        )
    assert sum(r > 1.0 for r in before) > 25  # the kinematic limits alone ask too much of most
    assert max(after) <= TORQUE_SHARE + 1e-6


def test_feasible_circle_within_the_drives() -> None:
    """The 3 m/s circle's torque-feasible timing asks at most the share, the kinematic one more."""
    f = inverse_dynamics()
    base = retime(load_path("circle"), 3.0, 0)
    kinematic = feasible(base, ROBOT, gridpoints=400)
    timed = feasible(base, ROBOT, gridpoints=400, dynamics=f)
    assert torque_ratio(kinematic, ROBOT, f).max() > 1.0
    assert torque_ratio(timed, ROBOT, f).max() < TORQUE_SHARE + 0.01  # between grid points
    assert timed.duration > kinematic.duration


def test_feasible_needs_limits_with_a_plain_callable() -> None:
    """A bare inverse-dynamics callable needs its drives' limits."""
    f = inverse_dynamics()
    with pytest.raises(kr5sim.errors.InputError, match="limits"):
        feasible(retime(load_path("line"), 1.0, 0), ROBOT, dynamics=lambda q, v, a: f(q, v, a))


def test_feasible_retimes_a_task_with_ptp_moves() -> None:
    """`--timing feasible` on the pick-and-place cell keeps its PTP moves and times its lines."""
    config = RunConfig(path=str(CELL), timing="feasible", rate=50)
    setup = prepare(config)
    profile = prepare(config.replace(timing="profile"))
    ptp_durations = [seg.duration for seg in setup.path.segments if isinstance(seg, PTP)]
    assert ptp_durations == [seg.duration for seg in profile.path.segments if isinstance(seg, PTP)]
    assert setup.path.schedule is not None
    assert torque_summary(setup)["torque_peak_ratio"] < TORQUE_SHARE + 0.01


def test_plan_json_reports_the_torque_and_each_move(capsys: pytest.CaptureFixture[str]) -> None:
    """`plan --json` carries torque_peak_ratio and each PTP move's accel_scale; the text a torque line."""
    assert main(["plan", "--path", str(CELL), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["summary"]
    assert summary["torque_peak_ratio"] < 1.0
    assert [m["segment"] for m in summary["ptp_moves"]] == [2, 3]
    assert all(0.0 < m["accel_scale"] <= 1.0 for m in summary["ptp_moves"])
    assert main(["plan", "--path", str(CELL)]) == 0
    assert "torque" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.parametrize("path", ["line", "circle"])
@pytest.mark.parametrize("payload", ["none", 5.0])
def test_fast_feasible_runs_never_saturate(path: str, payload: object) -> None:
    """The docs' fast `--timing feasible` runs (guide/motion.md: 3 m/s, constant speed, 50 Hz) never
    saturate a drive."""
    log = kr5sim.run(path=path, speed=3, accel=0, timing="feasible", rate=50, payload=payload)
    assert not log.summary["torque_saturated"]
    assert log.summary["torque_peak_ratio"] < 0.95


@pytest.mark.slow
def test_fifty_random_ptp_runs_never_saturate() -> None:
    """50 seeded random PTP moves at 100 % run on the ideal plant at 50 Hz without saturating a drive."""
    rng = np.random.default_rng(1)
    lim = ROBOT.joint_limits
    ratios = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        while len(ratios) < 50:
            q0, q1 = rng.uniform(lim[:, 0], lim[:, 1]), rng.uniform(lim[:, 0], lim[:, 1])
            path = CartesianPath((ptp(ROBOT, q0, q1, 1.0),), np.ones(1))
            try:
                log = kr5sim.run(path=path, rate=50, q_start=tuple(q0))
            except (CollisionError, ContactError):  # the draw passes through the floor or the arm
                continue
            assert not log.summary["torque_saturated"]
            ratios.append(log.summary["torque_peak_ratio"])
    assert max(ratios) < 0.95


def test_payload_slows_a_move() -> None:
    """The same move with 5 kg on the flange is fitted slower than without."""
    q0, q1 = np.array([-2.0, 0.3, 0.5, 2.0, 1.5, -3.0]), np.array([2.0, -0.5, 1.2, -2.0, -1.5, 3.0])
    move = ptp_trajectory(q0, q1, robot=ROBOT)
    bare, loaded = inverse_dynamics(), inverse_dynamics(payload=make_payload(5.0))
    assert (
        within_drives(move, loaded, loaded.force_limit, robot=ROBOT).duration
        > within_drives(move, bare, bare.force_limit, robot=ROBOT).duration
    )
