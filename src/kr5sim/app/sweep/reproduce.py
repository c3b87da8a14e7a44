"""The command that reproduces one run of a sweep: `kr5sim run` with its inputs, its path a built-in, a
task file, or (for a generated path) a task file written beside the report."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from kr5sim.files import StagedSet

FLAGS = {  # a run's key -> kr5sim run's flag
    "planner": "--planner",
    "controller": "--controller",
    "criterion": "--criterion",
    "rate": "--rate",
    "speed": "--speed",
    "accel": "--accel",
    "interp": "--interp",
    "servo": "--servo",
    "tool": "--tool",
    "payload": "--payload",
    "plant": "--plant",
}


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


def reproducer(runs: list[dict[str, Any]], folder: Path) -> Callable[[Mapping[str, Any]], str]:
    """`reproduce(row) -> command` for a report in `folder`: generated paths are written as task files
    into `folder/paths/` when first asked for."""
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
        parts = ["kr5sim run --path", where]
        for key, flag in FLAGS.items():
            value = run.get(key)
            if value is None or value in ("", "none") or (isinstance(value, float) and math.isnan(value)):
                continue
            parts += [flag, str(value)]
        return " ".join(parts)

    return reproduce
