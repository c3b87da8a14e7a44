"""Peak memory of a simulated run against its length: each run in a fresh process, against a baseline
process that imports kr5sim and builds the same plan without simulating.

Run:  .venv/bin/python benchmarks/bench_memory.py [--decimation 100]

The paper's line (25 Hz, pd-id) with 0 s to 30 min of settling after it: the physics steps grow
600-fold while the run keeps every `decimation`-th step; the kept log is `ROW_BYTES` per row.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

CODE = """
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


def peak(settle: float, decimation: int) -> tuple[float, int]:
    out = subprocess.run(
        [sys.executable, "-c", CODE, str(settle), str(decimation)], capture_output=True, text=True, check=True
    ).stdout.split()
    return float(out[0]), int(out[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decimation", type=int, default=100)
    args = parser.parse_args()
    from kr5sim.sim.log import ROW_BYTES

    base, _ = peak(-1.0, 1)
    print(f"baseline process (imports and plan, no run): {base:.0f} MB peak; a kept log row is {ROW_BYTES} B")
    header = ("settle [s]", "physics steps", "kept rows", "peak [MB]", "over baseline")
    print("  ".join(f"{h:>{w}}" for h, w in zip(header, (10, 13, 9, 9, 13), strict=True)))
    for settle in (0.0, 60.0, 300.0, 1800.0):
        mb, steps = peak(settle, args.decimation)
        rows = -(-steps // args.decimation)
        print(f"{settle:10.0f}  {steps:13,}  {rows:9,}  {mb:9.0f}  {mb - base:13.0f}")


if __name__ == "__main__":
    main()
