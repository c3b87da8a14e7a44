"""Benchmark the controller host (`kr5sim.sim.host`): a controller asked in its own process against the
same controller asked in this one.

Run:  .venv/bin/python benchmarks/bench_controller_host.py [--repeat 5] [--ticks 2000] [--rate 50] [--smoke]
(--smoke: --repeat 1 --ticks 20)

Per tick: `guard.ask` of one tick (the paper's line's first, with the pd-id plant's inverse dynamics)
`--ticks` times, for a controller that answers at once (`tick.previous`) and for examples/dls_controller.py
(a Jacobian, a solve and a null-space step per tick), in this process and hosted (`isolated`): the
time per tick [us] and the host's extra cost. Whole run: `kr5sim.run` of the paper's line at `--rate`
with examples/dls_controller.py, given as an object (in this process) and as its file
(`examples/dls_controller.py:DampedLeastSquares`, hosted: the child's fork, import and end included);
the best of `--repeat`, and the ratio; and a host's start (fork, import, construction) and end on
their own. Everything in the same process, one thread.
"""

import os

os.environ.update(dict.fromkeys(("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import importlib.util
import platform
import time
from pathlib import Path

import _common
import mujoco
import numpy as np

import kr5sim
from kr5sim.sim.controller_loading import load_controller
from kr5sim.sim.guard import ask
from kr5sim.sim.host import isolated

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "dls_controller.py"
SPEC = "examples/dls_controller.py:DampedLeastSquares"


def hold(tick):
    """Answers at once: the host's own cost."""
    return tick.previous


def first_tick(rate):
    """The paper's line's first tick at `rate`, as a closed-loop run asks it (inverse dynamics live)."""
    planned = kr5sim.plan(kr5sim.KR5(), kr5sim.sample(kr5sim.load_path("line"), rate=rate), "analytic")
    seen, track = [], kr5sim.sim.ResolvedRate()

    def grab(tick):
        seen.append(tick)
        return track(tick)

    kr5sim.simulate(planned, controller=grab, settle=0.0)
    return seen[0]


def per_tick(controller, tick, count, repeat):
    """The best time per tick [s] over `repeat` rounds of `count` asks."""
    best = np.inf
    for _ in range(repeat):
        tic = time.perf_counter()
        for _ in range(count):
            ask(controller, tick, "bench", 1.0)
        best = min(best, (time.perf_counter() - tic) / count)
    return best


def whole_run(controller, rate, repeat):
    """The best wall time [s] of `kr5sim.run` of the line at `rate` with `controller`."""
    best = np.inf
    for _ in range(repeat):
        tic = time.perf_counter()
        log = kr5sim.run("line", rate=rate, controller=controller)
        best = min(best, time.perf_counter() - tic)
    return best, log


def start_and_end(repeat):
    """The best times [s] of a host's start (fork, the file's import, the construction) and its end."""
    starts, ends = [], []
    for _ in range(repeat):
        tic = time.perf_counter()
        hosted, _ = load_controller(SPEC)
        starts.append(time.perf_counter() - tic)
        tic = time.perf_counter()
        hosted.end()
        ends.append(time.perf_counter() - tic)
    return min(starts), min(ends)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--rate", type=float, default=50.0)
    args = _common.parse(parser, repeat=1, ticks=20)
    print(f"{platform.machine()}, Python {platform.python_version()}, MuJoCo {mujoco.__version__}")
    os.chdir(ROOT)
    found = importlib.util.spec_from_file_location("dls_controller_bench", EXAMPLE)
    module = importlib.util.module_from_spec(found)
    found.loader.exec_module(module)
    tick = first_tick(args.rate)
    print(f"\nper tick (best of {args.repeat} x {args.ticks} asks) [us]")
    print(f"{'controller':<22}{'in process':>12}{'hosted':>10}{'extra':>10}{'ratio':>8}")
    for label, make in (("answers at once", lambda: hold), ("dls_controller", module.DampedLeastSquares)):
        local = make()
        hosted = isolated(make(), label)
        hosted.reset()
        try:
            inside = per_tick(local, tick, args.ticks, args.repeat)
            outside = per_tick(hosted, tick, args.ticks, args.repeat)
        finally:
            hosted.end()
        print(
            f"{label:<22}{inside * 1e6:12.1f}{outside * 1e6:10.1f}{(outside - inside) * 1e6:10.1f}"
            f"{outside / inside:8.1f}"
        )
    start, end = start_and_end(args.repeat)
    print(f"\na host's start (fork, import, construction) {start * 1e3:.1f} ms, its end {end * 1e3:.1f} ms")
    inside, log = whole_run(module.DampedLeastSquares(), args.rate, args.repeat)
    outside, hosted_log = whole_run(SPEC, args.rate, args.repeat)
    assert np.array_equal(log.q, hosted_log.q), "the hosted run differs from the one in process"
    steps, ticks = len(log.t), int(log.tick.max()) + 1
    where = f"the paper's line at {args.rate:g} Hz ({ticks} ticks, {steps} steps)"
    print(f"\nwhole run: {where}, best of {args.repeat}")
    print(f"  in process  {inside * 1e3:8.1f} ms")
    print(f"  hosted      {outside * 1e3:8.1f} ms   ({outside / inside:.2f}x; same states bit for bit)")


if __name__ == "__main__":
    main()
