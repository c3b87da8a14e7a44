"""Benchmark the planners on the paper's jobs, against the paper's seconds and a plain numpy baseline.

Run:  .venv/bin/python benchmarks/bench_planners.py [--rounds 3] [--repeat 10] [--smoke]
(--smoke: --rounds 1 --repeat 1)

Jobs (the paper's Tables 3 and 4, b6 = 0, one thread, time.perf_counter; kr5sim and its baseline
get the same calls: the best of --repeat calls in a row, the minimum over --rounds rounds that each
time every job and baseline in turn):
- analytic: the 100-step line and circle, IK + one branch per step (`KR5.follow`), per criterion.
  Baseline: the same rule written step by step (IK per pose, multi-turn equivalents, deviation cost,
  pick), as tests/test_selection.py's reference does.
- jacobian: eq. 14 open loop at 100 and 800 steps, the joint angles alone (as the paper times them)
  and the whole call with its per-sample diagnostics. Baseline: the same loop with numpy's batched
  `KR5.jacobian` and `np.linalg.solve` per step.
Both baselines are checked to give the same joint angles before timing. Targets: the
100-step analytic line under 2 ms (`KR5.follow` of every criterion, and the whole `plan(...,
"analytic")` with its diagnostics), the 800-step Jacobian run under 20 ms (the joint angles, and the
whole call).
"""

import os

os.environ.update(dict.fromkeys(("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import platform
import sys
import time

import _common
import numpy as np

from kr5sim import KR5, plan
from kr5sim.app.paper import PAPER_TABLE3, PAPER_TABLE4
from kr5sim.geometry import equivalent_in_limits
from kr5sim.kinematics.selection import deviation_cost, pick
from kr5sim.planning import paper_circle, paper_line, sample, start_configuration
from kr5sim.planning.jacobian import plan_jacobian, pose_increments


def rounds_min(methods, rounds, repeat):
    """Seconds per call of each method: the best of `repeat` calls in a row, the minimum over `rounds`
    interleaved rounds (each round calls every method in turn, so a machine that gets busier slows
    all of them). A method returning a float is timed by it (Plan.elapsed_s), any other by the wall."""
    best = dict.fromkeys(methods, np.inf)
    for _ in range(rounds):
        for name, fn in methods.items():
            for _ in range(repeat):
                tic = time.perf_counter()
                out = fn()
                took = time.perf_counter() - tic
                best[name] = min(best[name], out if isinstance(out, float) else took)
    return best


def follow_step_by_step(robot, poses, criterion):
    """Baseline: the selection rule one pose at a time (no batching, no table)."""
    lo, hi = robot.joint_limits.T
    if criterion == "manipulability":
        res = robot.ik(poses[0], check=False)
        usable = res.within_limits
        prev = res.q[pick(-robot.manipulability(np.where(usable[:, None], res.q, 0.0)), usable)]
        rule = "all"
    else:
        prev, rule = robot.home, criterion
    out = []
    for pose in poses:
        res = robot.ik(pose, check=False)
        cand, ok = equivalent_in_limits(res.q, lo, hi, prev)
        usable = res.exists & ok.all(axis=-1)
        prev = cand[
            pick(deviation_cost(cand, prev, rule, robot.weights), usable, deviation_cost(cand, prev, "all"))
        ]
        out.append(prev)
    return np.array(out)


def jacobian_numpy(robot, samples, q0):
    """Baseline: eq. 14 with the batched Jacobian and numpy's 6x6 solve at every step."""
    dx = pose_increments(samples.pose)
    q = [q0]
    for k in range(len(dx)):
        q.append(q[-1] + np.linalg.solve(robot.jacobian(q[-1]), dx[k]))
    return np.array(q)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=10, help="calls in a row per round (the best kept)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (the minimum kept)")
    args = _common.parse(parser, rounds=1, repeat=1)
    robot = KR5()
    paths = {"line": paper_line(), "circle": paper_circle()}
    print(
        f"{platform.machine()} {platform.processor()}, Python {platform.python_version()},"
        f" numpy {np.__version__}; min of {args.rounds} interleaved rounds, best of {args.repeat} calls each"
    )

    methods = {}  # every job and baseline, timed together in interleaved rounds
    line100 = sample(paths["line"], steps=100)
    methods["plan line"] = lambda: plan(robot, line100, "analytic")
    for criterion in PAPER_TABLE4:
        for name, path in paths.items():
            poses = sample(path, steps=100).pose
            fast = robot.follow(poses, criterion=criterion).q
            if not np.allclose(fast, follow_step_by_step(robot, poses, criterion), atol=1e-9):
                sys.exit(f"MISMATCH: baseline and follow disagree on {name}/{criterion}")
            methods[f"follow {name} {criterion}"] = lambda p=poses, c=criterion: robot.follow(p, criterion=c)
            methods[f"base {name} {criterion}"] = lambda p=poses, c=criterion: follow_step_by_step(
                robot, p, c
            )
    for steps in (100, 800):
        for name, path in paths.items():
            samples = sample(path, steps=steps)
            q0 = start_configuration(robot, samples)
            fast = plan_jacobian(robot, samples, q0).q
            if not np.allclose(fast, jacobian_numpy(robot, samples, q0), atol=1e-9):
                sys.exit(f"MISMATCH: baseline and plan_jacobian disagree on {name}/{steps}")
            key = f"{name} {steps}"
            methods[f"q {key}"] = lambda s=samples, q=q0: plan_jacobian(robot, s, q).elapsed_s  # angles only
            methods[f"all {key}"] = lambda s=samples, q=q0: plan_jacobian(robot, s, q)
            methods[f"plan {key}"] = lambda s=samples: plan(robot, s, "jacobian")
            methods[f"base {key}"] = lambda s=samples, q=q0: jacobian_numpy(robot, s, q)
    t = rounds_min(methods, args.rounds, args.repeat)

    print("\nanalytic IK + selection, 100 steps (paper Table 4):")
    print(
        f"{'job':<24} {'kr5sim [ms]':>11} {'baseline [ms]':>13} {'ratio':>6} {'paper [s]':>9} {'speed-up':>9}"
    )
    worst_line = 0.0
    for criterion, paper_s in PAPER_TABLE4.items():
        for col, name in enumerate(paths):
            fast, base = t[f"follow {name} {criterion}"], t[f"base {name} {criterion}"]
            if name == "line":
                worst_line = max(worst_line, fast)
            print(
                f"{name + ' ' + criterion:<24} {fast * 1e3:>11.3f} {base * 1e3:>13.3f} {base / fast:>5.1f}x"
                f" {paper_s[col]:>9.3f} {paper_s[col] / fast:>8,.0f}x"
            )
    whole = t["plan line"]
    print(
        f"slowest 100-step line, KR5.follow: {worst_line * 1e3:.3f} ms; the whole plan(robot,"
        f" sample(paper_line(), steps=100), 'analytic') with its diagnostics: {whole * 1e3:.3f} ms"
        " (target < 2 ms:"
        f" {'met' if max(worst_line, whole) < 2e-3 else 'MISSED'})"
    )

    print("\nJacobian inverse, eq. 14 open loop (paper Table 3):")
    print(
        f"{'job':<24} {'kr5sim [ms]':>11} {'baseline [ms]':>13} {'ratio':>6} {'paper [s]':>9} {'speed-up':>9}"
        f" {'with diagnostics [ms]':>22} {'plan() [ms]':>12}"
    )
    worst_800 = worst_800_all = 0.0
    for steps in (100, 800):
        for col, name in enumerate(paths):
            key = f"{name} {steps}"
            fast, base, everything, planned = (
                t[f"q {key}"],
                t[f"base {key}"],
                t[f"all {key}"],
                t[f"plan {key}"],
            )
            paper_s = PAPER_TABLE3[steps][1 + 2 * col]
            if steps == 800:
                worst_800, worst_800_all = max(worst_800, fast), max(worst_800_all, planned, everything)
            print(
                f"{key + ' steps':<24} {fast * 1e3:>11.3f} {base * 1e3:>13.3f} {base / fast:>5.1f}x"
                f" {paper_s:>9.3f} {paper_s / fast:>8,.0f}x {everything * 1e3:>22.3f} {planned * 1e3:>12.3f}"
            )
    print(
        f"slowest 800-step run: {worst_800 * 1e3:.3f} ms the joint angles, {worst_800_all * 1e3:.3f} ms"
        f" the whole call (target < 20 ms: {'met' if worst_800 < 20e-3 else 'MISSED'},"
        f" {'met' if worst_800_all < 20e-3 else 'MISSED'})"
    )
    print("kr5sim [ms]: the joint angles (Plan.elapsed_s); with diagnostics: the whole plan_jacobian call,")
    print("which adds the branch classification, FK errors, sigma_min and joint speeds of every sample;")
    print("plan(): plan(robot, samples, 'jacobian'), the start configuration's IK too")


if __name__ == "__main__":
    main()
