"""Derived acceleration limits beside KUKA's KR 8 R1440-2 arc HW.

Run:  .venv/bin/python benchmarks/torque_limits.py [--moves 50] [--poses 2000] [--smoke]
(--smoke: --moves 3 --poses 50)

The PTP acceleration scale `within_drives` leaves (its drive_scale squared) over `--moves` seeded
random PTP moves, with no load, 5 kg and the 50 Hz servo term; then the worst case of one axis alone
over `--poses` random poses, a_i = (0.9 L_i - max |g_i|) / max M_ii, beside kr5sim's MAX_ACCEL and
KUKA's.
"""

import argparse

import _common
import numpy as np

from kr5sim.kinematics import KR5
from kr5sim.planning.ptp import MAX_ACCEL, ptp_trajectory, within_drives
from kr5sim.sim import inverse_dynamics, make_payload

KUKA = np.array([12.8, 9.9, 7.0, 47.7, 49.0, 215.0])  # KUKA's KR 8 R1440-2 arc HW, A1..A6, beside MAX_ACCEL


def scales(robot, moves):
    """Per load case: the acceleration scales (drive_scale squared) of `moves` seeded random PTP moves."""
    lim = robot.joint_limits
    for label, f in (
        ("no load, no servo term", inverse_dynamics()),
        ("5 kg, no servo term", inverse_dynamics(payload=make_payload(5.0))),
        ("no load, 50 Hz servo term", inverse_dynamics(rate=50.0)),
    ):
        rng = np.random.default_rng(0)
        found = []
        for _ in range(moves):
            q0, q1 = rng.uniform(lim[:, 0], lim[:, 1]), rng.uniform(lim[:, 0], lim[:, 1])
            trajectory = ptp_trajectory(q0, q1, robot=robot)
            found.append(within_drives(trajectory, f, f.force_limit, robot=robot).drive_scale)
        s2 = np.array(found) ** 2
        print(
            f"{label}: accel_scale min {s2.min():.3f} median {np.median(s2):.3f}; effective A1..A6 at the"
            f" median {np.round(MAX_ACCEL * np.median(s2), 1)},"
            f" at the worst {np.round(MAX_ACCEL * s2.min(), 1)}"
        )


def worst_single_axis(robot, poses):
    """a_i = (0.9 L_i - max |g_i|) / max M_ii over `poses` seeded random poses, beside MAX_ACCEL and
    KUKA's."""
    f = inverse_dynamics()
    lim, limit = robot.joint_limits, f.force_limit
    q = np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1], size=(poses, 6))
    z = np.zeros_like(q)
    g = np.abs(f(q, z, z))
    inertia = np.stack(
        [f(q, z, np.tile(np.eye(6)[i], (len(q), 1)))[:, i] - f(q, z, z)[:, i] for i in range(6)], axis=1
    )
    worst = (0.9 * limit - g.max(0)) / inertia.max(0)
    print(
        "M_ii max", inertia.max(0).round(3), "M_ii min", inertia.min(0).round(3), "|g| max", g.max(0).round(1)
    )
    print(f"worst-case single-axis (0.9 L - max|g|)/max M_ii over {poses} poses:", worst.round(1))
    print(
        "kr5sim MAX_ACCEL",
        MAX_ACCEL,
        "KUKA KR 8 R1440-2",
        KUKA,
        "ratio kr5sim/KUKA",
        (MAX_ACCEL / KUKA).round(2),
        "worst/KUKA",
        (worst / KUKA).round(2),
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=50, help="seeded random PTP moves per load case")
    parser.add_argument("--poses", type=int, default=2000, help="seeded random poses for the worst case")
    args = _common.parse(parser, moves=3, poses=50)
    robot = KR5()
    scales(robot, args.moves)
    worst_single_axis(robot, args.poses)


if __name__ == "__main__":
    main()
