"""Seeded random PTP moves at 100 % override simulated on the ideal plant: how many saturate a drive.

Run:  .venv/bin/python benchmarks/torque_ptp_runs.py [RATE] [--moves 50] [--smoke]
(RATE: the plan's rate [Hz], 50 by default; --smoke: --moves 2)

Moves whose run stops on a collision or a contact are skipped (and counted) until `--moves` have run.
"""

import argparse
import time
import warnings

import _common
import numpy as np

import kr5sim
from kr5sim.errors import CollisionError, ContactError
from kr5sim.kinematics import KR5
from kr5sim.planning import CartesianPath
from kr5sim.planning.ptp import ptp


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rate", type=float, nargs="?", default=50.0, help="the plan's rate [Hz]")
    parser.add_argument("--moves", type=int, default=50, help="seeded random PTP moves that run")
    args = _common.parse(parser, moves=2)
    warnings.simplefilter("ignore")
    robot = KR5()
    lim = robot.joint_limits
    rng = np.random.default_rng(1)
    ratios, sat, skipped = [], 0, 0
    t0 = time.perf_counter()
    while len(ratios) < args.moves:
        q0, q1 = rng.uniform(lim[:, 0], lim[:, 1]), rng.uniform(lim[:, 0], lim[:, 1])
        path = CartesianPath((ptp(robot, q0, q1, 1.0),), np.ones(1))
        try:
            log = kr5sim.run(path=path, rate=args.rate, q_start=tuple(q0))
        except (CollisionError, ContactError):
            skipped += 1
            continue
        s = log.summary
        ratios.append(s["torque_peak_ratio"])
        sat += bool(s["torque_saturated"])
    print(
        f"rate {args.rate}: {len(ratios)} runs ({skipped} skipped for contact), saturated {sat}, peak ratio"
        f" max {max(ratios):.3f} median {np.median(ratios):.3f}, {time.perf_counter() - t0:.0f} s"
    )


if __name__ == "__main__":
    main()
