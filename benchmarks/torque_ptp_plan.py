"""Seeded random PTP moves at an override: peak torque over the drives before and after `within_drives`.

Run:  .venv/bin/python benchmarks/torque_ptp_plan.py [OVERRIDE] [--moves 50] [--smoke]
(OVERRIDE: the PTP override, 1 = 100 %, the default; --smoke: --moves 3)
"""

import argparse
import time

import _common
import numpy as np

from kr5sim.kinematics import KR5
from kr5sim.planning.ptp import peak_ratio, ptp_trajectory, torque_terms, within_drives
from kr5sim.sim.dynamics import inverse_dynamics


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("override", type=float, nargs="?", default=1.0, help="PTP override (1 = 100 %%)")
    parser.add_argument("--moves", type=int, default=50, help="seeded random PTP moves")
    args = _common.parse(parser, moves=3)
    robot = KR5()
    f = inverse_dynamics()
    limit = f.force_limit
    rng = np.random.default_rng(0)
    lim = robot.joint_limits
    before, after, scales = [], [], []
    t0 = time.perf_counter()
    for _ in range(args.moves):
        q0 = rng.uniform(lim[:, 0], lim[:, 1])
        q1 = rng.uniform(lim[:, 0], lim[:, 1])
        trajectory = ptp_trajectory(q0, q1, args.override, robot=robot)
        before.append(peak_ratio(torque_terms(trajectory, f), limit).max())
        scaled = within_drives(trajectory, f, limit, robot=robot)
        after.append(peak_ratio(torque_terms(scaled, f), limit).max())
        scales.append(scaled.drive_scale)
    b, a, n = np.array(before), np.array(after), args.moves
    print(
        f"override {args.override}: before: over 1.0 {int((b > 1).sum())}/{n} median {np.median(b):.2f}"
        f" max {b.max():.2f}; after: max {a.max():.4f}; sigma min {min(scales):.3f}"
        f" median {np.median(scales):.3f}; {time.perf_counter() - t0:.1f} s"
    )


if __name__ == "__main__":
    main()
