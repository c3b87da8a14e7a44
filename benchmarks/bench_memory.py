"""Peak memory of a simulated run against its length, each run in a fresh process.

Run:  .venv/bin/python benchmarks/bench_memory.py [--decimation 100] [--cli-only | --settle-only | --stages]
      [--speeds 0.0032 0.0008 0.0002] [--settles 0 60 300 1800] [--smoke]
(--smoke: all three tables at --speeds 0.25 --settles 0, a few thousand steps each)

Three tables:
- `kr5sim run --path circle --speed S --json` (no log asked, every step kept) at 0.3, 1.2 and 4.8 M
  physics steps (S = 0.0032, 0.0008, 0.0002 m/s): the process's peak RSS when the simulation starts
  (imports, the path, the plan and its clearance check) and at the end (getrusage's ru_maxrss).
- `--stages`: the same three runs' preparation, stage by stage (the path sampled, the analytic plan,
  its collision screen, pd-id's tick torques), without simulating: the process's peak RSS (VmHWM)
  after each stage, and each stage's work memory (tracemalloc's peak above what it keeps).
- The paper's line (25 Hz, pd-id) with 0 s to 30 min of settling after it: the physics steps grow
  600-fold while the run keeps every `decimation`-th step, against a baseline process that imports
  kr5sim and builds the same plan without simulating.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import _common

CLI = """
import io, json, resource, sys
from contextlib import redirect_stdout
import kr5sim.experiment.pipeline as pipeline
from kr5sim.app.cli import main

def peak():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

at_start = []  # the peak when the simulation starts: imports, path, plan, clearance check
simulate = pipeline.simulate
def timed(*args, **kwargs):
    at_start.append(peak())
    return simulate(*args, **kwargs)
pipeline.simulate = timed
out = io.StringIO()
with redirect_stdout(out):
    code = main(["run", "--path", "circle", "--speed", sys.argv[1], "--json"])
summary = json.loads(out.getvalue())["summary"]
print(code, at_start[0], peak(), summary["physics_steps"], summary["wall_time_s"])
"""

SETTLE = """
import resource, sys
from kr5sim import KR5, plan, run, sample, load_path
settle, decimation = float(sys.argv[1]), int(sys.argv[2])
if settle < 0:  # the baseline: the same imports and plan, no simulation
    plan(KR5(), sample(load_path("line", accel=1.0), rate=25), "analytic")
    steps = 0
else:
    steps = run(settle=settle, decimation=decimation).summary["physics_steps"]
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, steps)
"""

STAGES = """
import sys, tracemalloc
from kr5sim.experiment import RunConfig, prepare
from kr5sim.planning import plan, sample
from kr5sim.sim import Plant, check_plan
from kr5sim.sim.control import tick_torques

def hwm():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) / 1024 for line in status if line.startswith("VmHWM"))

def stage(make):
    tracemalloc.start()
    out = make()
    now, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(hwm(), (peak - now) / 1e6, now / 1e6, end=" ")
    return out

speed = float(sys.argv[1])
setup = prepare(RunConfig(path="circle", speed=speed))
path, robot = setup.path, setup.robot
plant = Plant(tool=robot.tool)  # the default servo, pd-id
print(hwm(), end=" ")
samples = stage(lambda: sample(path, rate=25))
planned = stage(lambda: plan(robot, samples, "analytic", "first3"))
stage(lambda: check_plan(planned))
stage(lambda: tick_torques(plant, planned.q, samples.t))
print(len(samples))
"""


def _python(code: str, *args: str) -> list[str]:
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, check=True
    ).stdout.split()


def cli_table(speeds: list[str]) -> None:
    """Peak RSS of `kr5sim run --path circle --speed S --json` at each of `speeds` [m/s] (0.3, 1.2 and 4.8 M
    steps by default)."""
    print("kr5sim run --path circle --speed S --json (no log asked; every step kept)")
    header = ("speed [m/s]", "physics steps", "at sim start [MB]", "peak [MB]", "run's own [MB]", "wall [s]")
    print("  ".join(f"{h:>{len(h)}}" for h in header))
    for speed in speeds:
        code, start, end, steps, wall = _python(CLI, speed)
        assert code == "0", code
        print(
            f"{speed:>11}  {int(steps):13,}  {float(start):17.0f}  {float(end):9.0f}"
            f"  {float(end) - float(start):14.0f}  {float(wall):8.1f}"
        )


def stages_table(speeds: list[str]) -> None:
    """Peak RSS after each stage of `kr5sim run --path circle --speed S`'s preparation, and its work."""
    print("the preparation of kr5sim run --path circle --speed S, stage by stage (no simulation)")
    print("VmHWM after the stage [MB] (its work memory above what it keeps, and what it keeps [MB])")
    names = ("sample", "plan", "check_plan", "tick_torques")
    print(f"{'speed [m/s]':>11}  {'ticks':>7}  {'imports':>7}  " + "  ".join(f"{n:>20}" for n in names))
    for speed in speeds:
        values = [float(v) for v in _python(STAGES, speed)]
        cells = [f"{values[i]:4.0f} ({values[i + 1]:4.1f}, {values[i + 2]:4.1f})" for i in range(1, 13, 3)]
        print(f"{speed:>11}  {int(values[13]):7,}  {values[0]:7.0f}  " + "  ".join(f"{c:>20}" for c in cells))


def settle_table(decimation: int, settles: list[float]) -> None:
    """Peak RSS of the paper's line with `settles` [s] of settling (0 s to 30 min by default), every
    `decimation`-th step kept."""
    from kr5sim.sim.log import ROW_BYTES

    base = float(_python(SETTLE, "-1", "1")[0])
    print(f"baseline process (imports and plan, no run): {base:.0f} MB peak; a kept log row is {ROW_BYTES} B")
    header = ("settle [s]", "physics steps", "kept rows", "peak [MB]", "over baseline")
    print("  ".join(f"{h:>{w}}" for h, w in zip(header, (10, 13, 9, 9, 13), strict=True)))
    for settle in settles:
        mb, steps = (float(v) for v in _python(SETTLE, str(settle), str(decimation)))
        rows = -(-int(steps) // decimation)
        print(f"{settle:10.0f}  {int(steps):13,}  {rows:9,}  {mb:9.0f}  {mb - base:13.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decimation", type=int, default=100)
    parser.add_argument("--cli-only", action="store_true", help="only the kr5sim run table")
    parser.add_argument("--settle-only", action="store_true", help="only the settling table")
    parser.add_argument("--stages", action="store_true", help="only the preparation's stages table")
    parser.add_argument("--speeds", nargs="+", default=["0.0032", "0.0008", "0.0002"], help="[m/s]")
    parser.add_argument("--settles", type=float, nargs="+", default=[0.0, 60.0, 300.0, 1800.0], help="[s]")
    args = _common.parse(parser, speeds=["0.25"], settles=[0.0])
    if args.stages or args.smoke:
        stages_table(args.speeds)
        if not args.smoke:
            return
    if not args.settle_only:
        cli_table(args.speeds)
    if not args.cli_only:
        settle_table(args.decimation, args.settles)


if __name__ == "__main__":
    main()
