"""The sweep engine's targets: the local pool on 2 cores against one worker, the per-task overhead,
memory per worker, and the digest from 1 and 2 workers (and a Dask LocalCluster, if installed).

Run:  .venv/bin/python benchmarks/bench_sweep.py [--runs 600] [--smoke]
(--smoke: --runs 4; the dask row needs the `sweep` extra: without dask.distributed it says so in one
line and leaves that row out)

The runs are the first N of the shipped study (examples/sweeps/paper_methods.toml), written to a
temporary folder; each engine's wall time, the sum of the runs' own wall times (their `wall_s`),
and the largest resident memory of the worker processes (getrusage of the children) are printed.
"""

import argparse
import resource
import tempfile
import time
from pathlib import Path

import _common

from kr5sim.app.sweep import engine, results, spec

STUDY = Path(__file__).resolve().parents[1] / "examples" / "sweeps" / "paper_methods.toml"


def timed(runs, out, meta, **options):
    tic = time.perf_counter()
    outcome = engine.run_sweep(runs, out, meta, **options)
    wall = time.perf_counter() - tic
    _, rows = results.read_rows(out)
    return wall, sum(float(r["wall_s"]) for r in rows), outcome["digest"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=600)
    args = _common.parse(parser, runs=4)
    sweep = spec.load_spec(STUDY)
    runs = spec.expand(sweep)[: args.runs]
    meta = {"name": sweep.name, "spec": str(sweep.file), "spec_digest": sweep.digest, "seed": sweep.seed}
    with tempfile.TemporaryDirectory() as folder:
        one = timed(runs, Path(folder) / "one.csv", meta, workers=1)
        two = timed(runs, Path(folder) / "two.csv", meta, workers=2)
        worker_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        print(f"{len(runs)} runs of {STUDY.name}")
        print(
            f"1 worker:  {one[0]:6.1f} s wall, runs {one[1]:6.1f} s,"
            f" mean run {one[1] / len(runs) * 1e3:.1f} ms"
        )
        print(f"2 workers: {two[0]:6.1f} s wall, runs {two[1]:6.1f} s")
        speedup = one[0] / two[0]
        overhead = (2 * two[0] - two[1]) / len(runs)
        print(f"speedup {speedup:.2f}x (target >= 1.8x: {'met' if speedup >= 1.8 else 'MISSED'})")
        share = overhead / (two[1] / len(runs))
        print(
            f"overhead per run {overhead * 1e3:.2f} ms, {share:.1%} of the mean run (target < 5 %:"
            f" {'met' if share < 0.05 else 'MISSED'})"
        )
        print(f"worker processes' peak resident memory {worker_mb:.0f} MB")
        print(f"digests equal (1 and 2 workers): {one[2] == two[2]}")
        if _common.optional("distributed", "sweep", "the dask LocalCluster row left out"):
            dask = timed(runs, Path(folder) / "dask.csv", meta, workers=2, engine="dask")
            print(f"dask LocalCluster, 2 workers: {dask[0]:6.1f} s wall; digest equal: {dask[2] == one[2]}")


if __name__ == "__main__":
    main()
