"""Benchmark the simulation runner against a bare Python mj_step loop on the same model and duration.

Run:  .venv/bin/python benchmarks/bench_sim.py [--repeat 10] [--rate 25] [--smoke]
(--smoke: --repeat 1)

The runner (`kr5sim.simulate`, every physics step logged, servo pd-id, linear interpolation) on
the paper's line at 0.25 m/s against a bare loop `d.ctrl[:] = ctrl[j]; mujoco.mj_step(m, d)` on the
same scene with the same commands (computed beforehand, untimed), the same number of steps, in the
same process, one thread. Planning is timed apart; the runner's time includes computing its commands
(inverse dynamics), the desired poses and the log. Prints the
ratio (target <= 1.5x) and the runner's realtime factor (target >= 100). Then the closed loop: the
same plan replayed by a controller in the loop (`Replay`, mj_step by step; its states equal the
rollout's), and the `resolved-rate` controller on the ideal and the realistic plant, against the
runner's time (no target: the closed loop is the general path, the rollout the fast one).
"""

import os

os.environ.update(dict.fromkeys(("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import platform
import time

import _common
import mujoco
import numpy as np

from kr5sim import KR5
from kr5sim.planning import paper_line, plan, sample
from kr5sim.sim import DEFAULT_SERVO, Plant, Replay, simulate
from kr5sim.sim.control import servo_inputs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--rate", type=float, default=25.0)
    args = _common.parse(parser, repeat=1)
    print(f"{platform.machine()}, Python {platform.python_version()}, MuJoCo {mujoco.__version__}")
    path = paper_line(0.25, 1.0)
    tic = time.perf_counter()
    planned = plan(KR5(), sample(path, rate=args.rate), "analytic", "first3")
    plan_s = time.perf_counter() - tic

    runner, bare = [], []
    for _ in range(args.repeat):
        tic = time.perf_counter()
        log = simulate(planned)
        runner.append(time.perf_counter() - tic)
        steps = log.summary["physics_steps"]
        sim = Plant(servo=DEFAULT_SERVO)
        times = np.arange(steps) * sim.model.opt.timestep
        _, ctrl, _ = servo_inputs(sim, planned.q, planned.samples.t, times, "linear")
        sim.reset(planned.q[0])  # after servo_inputs(): its inverse dynamics use the same MjData
        m, d = sim.model, sim.data
        tic = time.perf_counter()
        for j in range(steps):  # the same commands, no logging
            d.ctrl[:] = ctrl[j]
            mujoco.mj_step(m, d)
        bare.append(time.perf_counter() - tic)
    sim_time = log.summary["sim_time_s"]
    t_run, t_bare = min(runner), min(bare)
    print(
        f"path: paper line, {path.duration:.2f} s + settle, {steps} physics steps of 2 ms, {len(log)} logged"
    )
    print(f"planning (analytic, {len(planned.q)} ticks at {args.rate:g} Hz): {plan_s * 1e3:.2f} ms")
    print(
        f"bare mj_step loop: {t_bare * 1e3:8.2f} ms  ({steps / t_bare / 1e3:.0f}k steps/s,"
        f" {sim_time / t_bare:.0f}x realtime)"
    )
    print(
        f"kr5sim simulate:   {t_run * 1e3:8.2f} ms  ({sim_time / t_run:.0f}x realtime)  best of {args.repeat}"
    )
    ratio = t_run / t_bare
    print(
        f"runner / bare loop = {ratio:.2f}x (target <= 1.5x: {'met' if ratio <= 1.5 else 'MISSED'});"
        f" realtime factor {sim_time / t_run:.0f}"
        f" (target >= 100: {'met' if sim_time / t_run >= 100 else 'MISSED'})"
    )
    print(f"max tracking error of the timed run: {np.max(log.pos_err_mm):.3f} mm")
    loops = {
        "closed loop, Replay (the same run)": {"controller": Replay(planned)},
        "closed loop, resolved-rate": {"controller": "resolved-rate"},
        "closed loop, resolved-rate, realistic plant": {"controller": "resolved-rate", "plant": "realistic"},
    }
    for label, options in loops.items():
        best = min(_timed(lambda: simulate(planned, **options)) for _ in range(args.repeat))  # noqa: B023
        print(
            f"{label + ':':46s} {best * 1e3:8.2f} ms  ({best / t_run:.2f}x the runner,"
            f" {sim_time / best:.0f}x realtime)"
        )


def _timed(job):
    tic = time.perf_counter()
    job()
    return time.perf_counter() - tic


if __name__ == "__main__":
    main()
