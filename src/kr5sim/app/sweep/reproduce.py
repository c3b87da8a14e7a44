"""The command that reproduces one run of a sweep: `kr5sim run` with its inputs, its path a built-in, a
task file, or (for a generated path) a task file written beside the report; and the run's path as a KRL
program (`krl/R<run_id>.src` + `.dat` beside the report, `kr5sim krl export`'s), for a KR C to run."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from kr5sim.app.sweep.report_tables import run_command
from kr5sim.errors import Kr5simError
from kr5sim.experiment import check_value
from kr5sim.files import StagedSet
from kr5sim.krl import export


def task_text(definition: dict[str, Any]) -> str:
    """A task file (TOML, radians) for a generated line or circle's definition."""
    start = ", ".join(f"{v:.12g}" for v in definition["start"])
    lines = [
        f"name = {definition['label']!r}".replace("'", '"'),
        'angles = "rad"',
        f"start = [{start}]",
        "",
        "[[moves]]",
    ]
    if definition["kind"] == "line":
        end = ", ".join(f"{v:.12g}" for v in definition["end"])
        lines += ['type = "line"', f"to = [{end}]"]
    else:
        centre = ", ".join(f"{v:.12g}" for v in definition["center"])
        normal = ", ".join(f"{v:.12g}" for v in definition["normal"])
        lines += [
            'type = "circle"',
            f"center = [{centre}]",
            f"radius = {definition['radius']:.12g}",
            f"normal = [{normal}]",
        ]
    return "\n".join(lines) + "\n"


class Reproducer:
    """`reproduce(row) -> command` for a report in `folder`: generated paths are written as task files
    into `folder/paths/` when first asked for, and each asked-for run's path as a KRL program into
    `folder/krl/` (`written`; a path KRL cannot carry is in `refused` with why)."""

    def __init__(self, runs: list[dict[str, Any]], folder: Path) -> None:
        self.folder, self.written, self.refused = folder, list[Path](), list[str]()
        self.command = reproducer(runs, folder, self._krl)

    def __call__(self, row: Mapping[str, Any]) -> str:
        return self.command(row)

    def _krl(self, run: dict[str, Any], where: str) -> None:
        name = f"R{run['run_id']}"
        try:
            tool = check_value("tool", run.get("tool"))  # a name, a file or a b6 number: a Tool
            src, _ = export(where, self.folder / "krl", name=name, tool=tool)
        except Kr5simError as exc:
            self.refused.append(f"{name}: {exc}")
            return
        if src not in self.written:  # a run in two of the report's tables is written once
            self.written.append(src)


def reproducer(
    runs: list[dict[str, Any]], folder: Path, also: Callable[[dict[str, Any], str], None] | None = None
) -> Callable[[Mapping[str, Any]], str]:
    """`reproduce(row) -> command` for a report in `folder`: generated paths are written as task files
    into `folder/paths/` when first asked for; `also(run, path)` is told each run and the path its
    command runs."""
    by_id = {run["run_id"]: run for run in runs}

    def reproduce(row: Mapping[str, Any]) -> str:
        run = by_id.get(str(row.get("run_id")))
        if run is None:
            return "(the spec no longer has this run)"
        definition = run["path"]
        if definition["kind"] == "builtin":
            where = definition["name"]
        elif definition["kind"] == "task":
            where = definition["file"]
        else:
            target = folder / "paths" / f"{run['run_id']}.toml"
            target.parent.mkdir(parents=True, exist_ok=True)
            with StagedSet([target]) as staged:
                staged.temps[0].write_text(task_text(definition), encoding="utf-8")
                staged.commit()
            where = str(target)
        if also is not None:
            also(run, where)
        return run_command({**run, "path": where})  # the run's own inputs, its path one that runs

    return reproduce
