"""The cell's numbers: collision checking's cost per sample, feasible timing's durations, PTP moves.

Run:  .venv/bin/python benchmarks/bench_cell.py [--repeat 5] [--smoke]
(--smoke: the collision check timed once, the line alone re-timed at one speed)

- CollisionChecker.check on the paper line's 101 samples, without obstacles and with the pick-and-place
  cell's two (examples/pick_and_place.toml), per sample (the best of --repeat);
- `--timing feasible` on the paper line and circle at several requested speeds: the duration asked
  for, the re-timed one, and the peak joint speed and acceleration over their limits after;
- the cell's PTP moves at override 100 % and 40 %, and its run at 50 Hz (tracking, clearance,
  contacts, torque peaks).
"""

import argparse
import time
from pathlib import Path

import _common
import numpy as np

from kr5sim import KR5, run
from kr5sim.planning import feasible, load_path, paper_circle, paper_line, plan, retime, sample, timing_report
from kr5sim.sim import CollisionChecker, obstacles_of, plan_clearance

CELL = str(Path(__file__).resolve().parents[1] / "examples" / "pick_and_place.toml")


def best_of(job, repeat):
    times = []
    for _ in range(repeat):
        tic = time.perf_counter()
        job()
        times.append(time.perf_counter() - tic)
    return min(times)


SPEEDS = ((0.25, 1.0), (1.0, 0.0), (3.0, 0.0), (3.0, 10.0))  # [m/s], [m/s^2] (0: constant speed)


def checking(repeat):
    q = plan(KR5(), sample(paper_line(), steps=100), "analytic", "all").q
    cell = obstacles_of(load_path(CELL))
    print("| collision check | pairs | per sample [us] |\n|---|---|---|")
    for label, obstacles in (("no obstacles", ()), ("the cell's 2 obstacles", cell)):
        checker = CollisionChecker(obstacles=obstacles)
        per = best_of(lambda checker=checker: checker.check(q), repeat) / len(q) * 1e6
        print(f"| {label} | {len(checker.pairs)} | {per:.0f} |")


def timing(paths, speeds):
    robot = KR5()
    columns = [
        "path, requested",
        "duration asked [s]",
        "joint speed / limit asked",
        "feasible [s]",
        "speed / limit",
        "accel / limit",
    ]
    print("\n| " + " | ".join(columns) + " |\n|" + "---|" * len(columns))
    for name, build in paths:
        for speed, accel in speeds:
            asked = retime(build(), speed, accel)
            r = timing_report(asked, feasible(asked, robot), robot)
            profile = "constant" if accel == 0 else f"{accel:g} m/s^2 ramps"
            numbers = [r["duration_before"], r["speed_ratio_before"], r["duration_after"]]
            numbers += [r["speed_ratio_after"], r["accel_ratio_after"]]
            cells = [f"{name}, {speed:g} m/s {profile}"] + [f"{v:.3f}" for v in numbers]
            print("| " + " | ".join(cells) + " |")


def cell():
    print("\n| cell | PTP durations [s] | total [s] |\n|---|---|---|")
    for override in (100, 40):
        path = load_path(CELL, override=override)
        ptp = [f"{d:.3f}" for d, timed in zip(path.durations, path.timed, strict=True) if timed]
        print(f"| override {override} % | {', '.join(ptp)} | {path.duration:.2f} |")
    log = run(CELL, rate=50)
    s = log.summary
    clearance = plan_clearance_of(CELL)
    print(
        f"\ncell at 50 Hz: max / rms {s['pos_err_max_mm']:.3f} / {s['pos_err_rms_mm']:.3f} mm,"
        f" peak torque / limit {max(s['torque_peak_ratio_per_joint']):.2f},"
        f" joint speed / limit {s['joint_speed_peak_ratio']:.2f}, contacts {s['contacts']['steps']},"
        f" clearance {clearance:.1f} mm, wall {s['wall_time_s'] * 1e3:.0f} ms"
    )


def plan_clearance_of(task):
    robot = KR5(tool=load_path(task).tool)
    planned = plan(
        robot, sample(load_path(task, robot=robot, criterion="first3"), rate=50), "analytic", "first3"
    )
    return float(np.min(plan_clearance(planned).distance) * 1e3)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed collision checks (the best is kept)")
    args = _common.parse(parser, repeat=1)
    checking(args.repeat)
    paths = (("line", paper_line), ("circle", paper_circle))
    timing(paths[:1] if args.smoke else paths, SPEEDS[:1] if args.smoke else SPEEDS)
    cell()


if __name__ == "__main__":
    main()
