"""Time against the number of moves: tasks of 100, 400 and 1,600 short LIN and PTP moves, each stage apart.

Run:  .venv/bin/python benchmarks/bench_moves.py [--moves 100 400 1600] [--repeat 1] [--rate 25]
      [--ptp-every 4] [--stages load sample plan simulate [run]] [--smoke]
(--smoke: --moves 4 8, every stage, `run` too)

Each task zigzags 2 cm LIN moves round (0.9, 0, 0.9) m, the tool pointing down, 0.25 m/s, 1 m/s^2;
every `--ptp-every`-th move is a PTP move back to the start pose (0: none). Stages, timed apart in this
process (one thread, time.perf_counter, the best of --repeat): load (`kr5sim.experiment.prepare`: reading the
file, resolving its PTP moves), sample (`sample(path, rate=...)`), plan (analytic, first3) and
simulate (`kr5sim.sim.simulate`, every 100th step logged); `run` (not by default) is the whole
`kr5sim.run(task)` (its clearance check, summaries and log included). Prints each stage's time per
move [ms] and its ratio to the smallest size's per-move time: a linear stage stays near 1.0x, a
quadratic one grows with the size (4x per 4x moves).
"""

import os

os.environ.update(dict.fromkeys(("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

import _common
import mujoco

from kr5sim.experiment import RunConfig, prepare, run
from kr5sim.planning import plan, sample
from kr5sim.sim import simulate

STAGES = ("load", "sample", "plan", "simulate", "run")
STEP = 0.02  # [m] one LIN move


def task_text(moves: int, ptp_every: int) -> str:
    """A task of `moves` short moves: 2 cm LIN moves in a zigzag, every `ptp_every`-th a PTP move."""
    lines = ['name = "moves"', "speed = 0.25", "accel = 1.0", "start = [0.9, 0.0, 0.9, 0, 180, 0]"]
    x, y = 0.9, 0.0
    for k in range(moves):
        if ptp_every and k % ptp_every == ptp_every - 1:
            lines += ["[[moves]]", 'type = "ptp"', "to = [0.9, 0.0, 0.9, 0, 180, 0]"]
            x, y = 0.9, 0.0
            continue
        if k % 2 == 0:
            x = x + STEP if x < 0.9 + 5 * STEP else 0.9
        else:
            y = STEP if y == 0.0 else 0.0
        lines += ["[[moves]]", 'type = "line"', f"to = [{x:.4f}, {y:.4f}, 0.9, 0, 180, 0]"]
    return "\n".join(lines) + "\n"


def best_of(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        tic = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - tic)
    return min(times), out


def stages(file: Path, rate: float, repeat: int, wanted: tuple[str, ...]) -> dict[str, float]:
    """The seconds of each stage on the task `file` (each stage from the previous one's result)."""
    out: dict[str, float] = {}
    out["load"], setup = best_of(lambda: prepare(RunConfig(path=str(file))), repeat)
    path, robot = setup.path, setup.robot
    out["sample"], samples = best_of(lambda: sample(path, rate=rate), repeat)
    if "plan" in wanted or "simulate" in wanted:
        out["plan"], planned = best_of(lambda: plan(robot, samples, "analytic", "first3"), repeat)
    if "simulate" in wanted:
        out["simulate"], _ = best_of(lambda: simulate(planned, decimation=100), repeat)
    if "run" in wanted:
        out["run"], _ = best_of(lambda: run(str(file), rate=rate), repeat)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, nargs="+", default=[100, 400, 1600])
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--rate", type=float, default=25.0)
    parser.add_argument("--ptp-every", type=int, default=4, help="every N-th move is PTP (0: none)")
    parser.add_argument("--stages", nargs="+", choices=STAGES, default=list(STAGES[:4]))
    args = _common.parse(parser, moves=[4, 8], stages=list(STAGES))
    print(f"{platform.machine()}, Python {platform.python_version()}, MuJoCo {mujoco.__version__}")
    print(f"rate {args.rate:g} Hz, every {args.ptp_every}th move PTP, best of {args.repeat}")
    sizes = sorted(args.moves)
    table: dict[int, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as folder:
        for n in sizes:
            file = Path(folder) / f"moves_{n}.toml"
            file.write_text(task_text(n, args.ptp_every), encoding="utf-8")
            table[n] = stages(file, args.rate, args.repeat, tuple(args.stages))
            print(f"  {n} moves: " + ", ".join(f"{k} {v:.2f} s" for k, v in table[n].items()), flush=True)
    wanted = [s for s in STAGES if s in table[sizes[0]]]
    print("\nper move [ms] (ratio to the smallest size's per-move time)")
    print("| moves | " + " | ".join(wanted) + " | stages' total [s] |")
    print("| --: | " + " | ".join("--:" for _ in wanted) + " | --: |")
    for n in sizes:
        cells = []
        for stage in wanted:
            per, first = table[n][stage] / n, table[sizes[0]][stage] / sizes[0]
            cells.append(f"{1000 * per:.3g} ({per / first:.2f}x)")
        total = sum(v for k, v in table[n].items() if k != "run")
        print(f"| {n} | " + " | ".join(cells) + f" | {total:.2f} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
