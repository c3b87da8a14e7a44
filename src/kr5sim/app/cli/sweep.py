"""`kr5sim sweep SPEC`: run a sweep spec's every run, and `kr5sim sweep report RESULTS`: its report."""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path
from typing import Any

from kr5sim.errors import InputError


def add_sweep(sub: Any) -> None:
    sw = sub.add_parser(
        "sweep",
        help="evaluate methods over many tasks: a sweep spec's grid on all local cores or a Dask cluster",
        description="Expand a sweep spec (TOML: paths, random task generators with a seed, and a grid of"
        " axes) into runs and simulate every one, on a local process pool over the usable cores (or a"
        " Dask cluster), streaming one row per run to --out; `kr5sim sweep report RESULTS` writes the"
        " Markdown report with plots and report.html. Exit code 2 on a bad spec.",
    )
    sw.add_argument("spec", help="the sweep spec (TOML), or `report` followed by a results file")
    sw.add_argument("results", nargs="?", help="with `report`: the results file (.csv or .parquet)")
    sw.add_argument(
        "--out", metavar="FILE|DIR", help="results file (.csv, .parquet); with report: its folder"
    )
    sw.add_argument("--workers", type=int, metavar="N", help="worker processes (default: the usable cores)")
    sw.add_argument("--engine", default="local", choices=("local", "dask"), help="default local")
    sw.add_argument(
        "--scheduler", metavar="ADDRESS", help="a Dask scheduler (default DASK_SCHEDULER_ADDRESS)"
    )
    sw.add_argument(
        "--chunk", type=int, metavar="RUNS", help="runs per task (default: about a second of runs)"
    )
    sw.add_argument("--resume", action="store_true", help="skip the runs --out has already")
    sw.add_argument(
        "--logs", metavar="DIR", help="also write each run's log set as DIR/RUN_ID.* (3x the time)"
    )
    sw.add_argument(
        "--dry-run", action="store_true", help="print the run count, the CPU time estimate, the first rows"
    )
    sw.add_argument("--json", action="store_true", help="print the outcome as JSON")


def cmd_sweep(args: argparse.Namespace) -> str:
    if args.spec == "report":
        return _report(args)
    from kr5sim.app.sweep import engine, execute, spec

    sweep = spec.load_spec(args.spec)
    runs = spec.expand(sweep)
    if args.dry_run:
        estimate = spec.estimate(sweep, runs)
        shown = [
            {k: v for k, v in run.items() if k != "path"} | {"path": run["path"]["label"]} for run in runs[:5]
        ]
        if args.json:
            return json.dumps({"estimate": estimate, "first": shown})
        lines = [f"{estimate['runs']} runs, about {estimate['seconds_per_run'] * 1e3:.0f} ms each:"
                 f" {estimate['cpu_seconds']:.0f} CPU seconds"]  # fmt: skip
        return "\n".join(lines + [json.dumps(row) for row in shown])
    out = Path(args.out or Path(args.spec).with_suffix(".csv").name)
    meta = {"name": sweep.name, "spec": str(sweep.file), "spec_digest": sweep.digest, "seed": sweep.seed}
    execute_fn: Any = execute.execute
    if args.logs:  # each run's log files too, named by its run_id
        Path(args.logs).mkdir(parents=True, exist_ok=True)
        runs = [{**run, "log_path": str(Path(args.logs) / run["run_id"])} for run in runs]
        execute_fn = functools.partial(execute.execute, run_kwargs=logged_kwargs)
    outcome = engine.run_sweep(
        runs, out, meta, workers=args.workers, engine=args.engine, scheduler=args.scheduler,
        chunk=args.chunk, resume=args.resume, execute_fn=execute_fn,
    )  # fmt: skip
    if args.json:
        return json.dumps({**outcome, "out": str(out)})
    return (
        f"{outcome['runs']} runs ({outcome['skipped']} already there) in {outcome['wall_s']:.1f} s"
        f" -> {out}\ndigest {outcome['digest']}"
    )


def logged_kwargs(run: dict[str, Any]) -> dict[str, Any]:
    """A run's `kr5sim.run` arguments with its log files (`--logs`): module-level, so workers get it."""
    from kr5sim.app.sweep import spec

    return {**spec.run_kwargs(run), "log_path": run["log_path"]}


def _report(args: argparse.Namespace) -> str:
    if not args.results:
        raise InputError("give the results file: kr5sim sweep report RESULTS.csv [--out DIR]")
    from kr5sim.app.sweep import report, reproduce, results, spec

    folder = Path(args.out or Path(args.results).with_suffix("").name + "_report")
    meta, _ = results.read_rows(args.results)
    again = None  # the worst runs' commands, their generated paths written as task files beside the report
    if meta.get("spec") and Path(str(meta["spec"])).is_file():
        again = reproduce.reproducer(spec.expand(spec.load_spec(str(meta["spec"]))), folder)
    written = report.report_file(args.results, folder, reproduce=again)
    return f"wrote {written}"
