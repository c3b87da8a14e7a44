"""A sweep's report: per method its success rate and error spread, the failures by kind, the error against
rate and speed, the worst runs and their commands; Markdown and four PNGs, written as one set."""

from __future__ import annotations

import math
import shlex
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.files import StagedSet

Row = Mapping[str, Any]
INPUTS = ("path", "planner", "criterion", "controller", "rate", "speed", "accel", "interp", "servo", "tool",
          "payload", "plant")  # fmt: skip
NUMERIC_INPUTS = ("rate", "speed", "accel", "payload")
PLOTS = ("cdf.png", "success.png", "rate.png", "speed.png")
REPORT_FILES = ("report.md", *PLOTS)
WORST = 10  # ok runs listed by their largest error
ERR = "pos_err_max_mm"
# the statuses, in the report's order, and their colours
COLOURS = {"ok": "tab:green", "unreachable": "tab:gray", "planning": "tab:olive", "collision": "tab:red",
           "infeasible": "tab:orange", "diverged": "tab:purple", "controller": "tab:brown",
           "input": "tab:pink", "error": "black"}  # fmt: skip
STATUSES = tuple(COLOURS)
FLOOR_MM = 1e-12  # exact zeros drawn at this floor on the CDF's log axis


def number(value: object) -> float:
    """A cell as a float: NaN for "", None, text that is not a number; numbers and numeric text as is."""
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float("nan")


def cell(value: object, numeric: bool = False) -> str:
    """A cell as text: "" when absent (""/None/NaN); with `numeric`, numbers (also numeric text) as %g."""
    text = "" if value is None else str(value).strip()
    if numeric and math.isfinite(x := number(text)):
        return f"{x:g}"
    return "" if text.lower() == "nan" else text


def _input(row: Row, key: str) -> str:
    """An input of the row as text; "" when not set ("", None, NaN, "none": the spec's no-payload)."""
    text = cell(row.get(key), numeric=key in NUMERIC_INPUTS)
    return "" if text.lower() == "none" else text


def status(row: Row) -> str:
    """The row's status; "missing" when absent."""
    return cell(row.get("status")) or "missing"


def method_label(row: Row) -> str:
    """planner, " (criterion)" when set, " + controller" when set."""
    crit, ctrl = _input(row, "criterion"), _input(row, "controller")
    return (_input(row, "planner") or "?") + (f" ({crit})" if crit else "") + (f" + {ctrl}" if ctrl else "")


def run_command(row: Row) -> str:
    """`kr5sim run` with the row's inputs (only those that are set)."""
    words = ["kr5sim", "run"]
    for key in INPUTS:
        if _input(row, key):
            words += [f"--{key}", shlex.quote(_input(row, key))]
    return " ".join(words)


def _fmt(x: float, spec: str = ".4g") -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def _errors(rows: Sequence[Row], key: str = ERR) -> NDArray[np.float64]:
    """`key` over the ok runs among `rows`, NaNs left out."""
    x = np.array([number(r.get(key)) for r in rows if status(r) == "ok"], dtype=np.float64)
    return x[np.isfinite(x)]


def _median(x: NDArray[np.float64]) -> float:
    return float(np.median(x)) if x.size else float("nan")


def _by_method(rows: Sequence[Row]) -> dict[str, list[Row]]:
    groups: dict[str, list[Row]] = {}
    for row in rows:
        groups.setdefault(method_label(row), []).append(row)
    return groups


def _table(header: Sequence[str], body: Sequence[Sequence[str]], left: int = 1) -> list[str]:
    """A Markdown table: the first `left` columns left-aligned, the others right-aligned."""
    esc = [[c.replace("|", "\\|") for c in r] for r in [header, *body]]
    rule = ["---"] * left + ["--:"] * (len(header) - left)
    return ["| " + " | ".join(r) + " |" for r in [esc[0], rule, *esc[1:]]]


def headline_rows(rows: Sequence[Row]) -> list[list[str]]:
    """Per method: runs, success %, median / p95 / max of the max error (ok runs), median rms error."""
    out = []
    for label, group in _by_method(rows).items():
        err, rms = _errors(group), _errors(group, "pos_err_rms_mm")
        ok = sum(status(r) == "ok" for r in group)
        out.append([label, str(len(group)), f"{100 * ok / len(group):.1f}", _fmt(_median(err)),
                    _fmt(float(np.percentile(err, 95)) if err.size else math.nan),
                    _fmt(float(err.max()) if err.size else math.nan), _fmt(_median(rms))])  # fmt: skip
    return out


def failure_counts(rows: Sequence[Row]) -> tuple[list[str], dict[str, dict[str, int]]]:
    """The non-ok statuses present (in STATUSES' order, unknown ones after) and their count per method."""
    seen = {status(r) for r in rows} - {"ok"}
    kinds = [s for s in STATUSES if s in seen] + sorted(seen - set(STATUSES))
    counts = {
        label: {k: sum(status(r) == k for r in group) for k in kinds}
        for label, group in _by_method(rows).items()
    }
    return kinds, counts


def axis_medians(rows: Sequence[Row], axis: str) -> tuple[list[float], dict[str, list[float]]]:
    """The values of `axis` (rate or speed) and per method the median max error of its ok runs at each."""
    values = sorted({v for v in (number(r.get(axis)) for r in rows) if math.isfinite(v)})
    return values, {
        label: [_median(_errors([r for r in group if number(r.get(axis)) == v])) for v in values]
        for label, group in _by_method(rows).items()
    }


def worst_runs(rows: Sequence[Row]) -> list[Row]:
    """The WORST ok runs with the largest max error (largest first), then the first run of each failure."""
    ok = [r for r in rows if status(r) == "ok" and math.isfinite(number(r.get(ERR)))]
    ok.sort(key=lambda r: -number(r.get(ERR)))
    first: dict[str, Row] = {}
    for row in rows:
        first.setdefault(status(row), row)
    kinds, _ = failure_counts(rows)
    return ok[:WORST] + [first[k] for k in kinds]


def _worst_table(rows: Sequence[Row], reproduce: Callable[[Row], str]) -> list[str]:
    body = []
    for rank, row in enumerate(worst_runs(rows), 1):
        kind = status(row)
        inputs = ", ".join(f"{k} {_input(row, k)}" for k in INPUTS[4:] if _input(row, k))
        value = f"{_fmt(number(row.get(ERR)))} mm" if kind == "ok" else cell(row.get("message")) or "-"
        body.append([str(rank), cell(row.get("run_id")), kind, cell(row.get("path")), method_label(row),
                     inputs, value, f"`{reproduce(row)}`"])  # fmt: skip
    header = ["#", "run", "status", "path", "method", "inputs", "max error / message", "reproduce"]
    return _table(header, body, left=len(header))


def _axis_table(rows: Sequence[Row], axis: str, unit: str) -> list[str]:
    values, medians = axis_medians(rows, axis)
    if not values:
        return [f"No run sets a {axis}."]
    body = [[label, *map(_fmt, m)] for label, m in medians.items()]
    return _table(["method", *(f"{v:g} {unit}" for v in values)], body)


def report_markdown(rows: Sequence[Row], meta: Mapping[str, Any], reproduce: Callable[[Row], str]) -> str:
    """The report as Markdown, linking the four plots."""
    wall = sum(w for w in (number(r.get("wall_s")) for r in rows) if math.isfinite(w))
    versions = ", ".join(f"{k} {cell(v)}" for k, v in meta.items() if k.endswith("version") and cell(v))
    kinds, counts = failure_counts(rows)
    failures = [[label, *(str(c[k]) for k in kinds), str(sum(c.values()))] for label, c in counts.items()]
    parts = [
        f"# Sweep {cell(meta.get('name')) or '(unnamed)'}", "",
        f"- spec: `{cell(meta.get('spec'))}` (digest {cell(meta.get('spec_digest')) or '-'})",
        f"- seed: {cell(meta.get('seed'), numeric=True) or '-'}; results digest: {cell(meta.get('digest'))}",
        f"- runs: {len(rows)}; wall time: {wall:.1f} s (the sum over runs)",
        *([f"- versions: {versions}"] if versions else []), "",
        "## Methods", "",
        "Errors are the position error's maximum along each run [mm], over the runs that succeeded"
        " (status ok); p95 is numpy's linear percentile; rms is the median of the runs' rms errors.", "",
        *_table(["method", "runs", "success %", "median [mm]", "p95 [mm]", "max [mm]", "median rms [mm]"],
                headline_rows(rows)), "",
        "![error CDF](cdf.png)", "",
        "## Failures", "",
        *(_table(["method", *kinds, "total"], failures) if kinds else ["No run failed."]), "",
        "![success by status](success.png)", "",
        "## Error against rate", "", "Median max error [mm] of the ok runs.", "",
        *_axis_table(rows, "rate", "Hz"), "", "![error against rate](rate.png)", "",
        "## Error against speed", "", "Median max error [mm] of the ok runs.", "",
        *_axis_table(rows, "speed", "m/s"), "", "![error against speed](speed.png)", "",
        "## Worst runs", "",
        f"The {WORST} ok runs with the largest max error, then the first run of each failure.", "",
        *_worst_table(rows, reproduce),
    ]  # fmt: skip
    return "\n".join(parts) + "\n"


def _figure(title: str) -> tuple[Any, Any]:
    """An 800 x 500 figure outside pyplot (nothing to close), its axes titled."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5), dpi=100, layout="constrained")
    ax = fig.subplots()
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _no_data(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=14)


def plot_cdf(rows: Sequence[Row], target: Path) -> None:
    """The CDF of the max error per method over its ok runs, log x."""
    fig, ax = _figure("Max position error of the ok runs, per method")
    drawn = False
    for label, group in _by_method(rows).items():
        err = np.sort(np.maximum(_errors(group), FLOOR_MM))
        if err.size:
            ax.step(err, np.arange(1, err.size + 1) / err.size, where="post", label=label, lw=2)
            drawn = True
    if drawn:
        ax.set_xscale("log")
        ax.legend(fontsize=9)
    else:
        _no_data(ax, "no ok runs")
    ax.set_xlabel(f"max position error [mm] (log; exact 0 at {FLOOR_MM:g})")
    ax.set_ylabel("fraction of ok runs")
    ax.set_ylim(0, 1.02)
    fig.savefig(target, format="png")  # not bbox "tight": the image stays 800 x 500


def plot_success(rows: Sequence[Row], target: Path) -> None:
    """Per method a bar of its runs' shares by status (ok first)."""
    fig, ax = _figure("Runs by status, per method")
    groups = _by_method(rows)
    kinds, _ = failure_counts(rows)
    left = np.zeros(len(groups))
    for kind in ["ok", *kinds]:
        share = np.array([100 * sum(status(r) == kind for r in g) / len(g) for g in groups.values()])
        ax.barh(list(groups), share, left=left, label=kind, color=COLOURS.get(kind))
        left += share
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("share of runs [%]")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=len(kinds) + 1, fontsize=9)
    fig.savefig(target, format="png")  # not bbox "tight": the image stays 800 x 500


def plot_axis(rows: Sequence[Row], axis: str, unit: str, target: Path) -> None:
    """The median max error of the ok runs against `axis`, a line per method."""
    fig, ax = _figure(f"Median max position error of the ok runs against {axis}")
    values, medians = axis_medians(rows, axis)
    finite = [m for ms in medians.values() for m in ms if math.isfinite(m)]
    for label, ms in medians.items():
        ax.plot(values, ms, marker="o", lw=2, label=label)
    ax.set_xticks(values)
    if finite and min(finite) > 0 and max(finite) > 100 * min(finite):
        ax.set_yscale("log")
    if finite:
        ax.legend(fontsize=9)
    else:
        _no_data(ax, f"no ok runs with a {axis}")
    ax.set_xlabel(f"{axis} [{unit}]")
    ax.set_ylabel("median max position error [mm]")
    fig.savefig(target, format="png")  # not bbox "tight": the image stays 800 x 500


def write_report(
    rows: Sequence[Row],
    meta: Mapping[str, Any],
    out_dir: str | Path,
    reproduce: Callable[[Row], str] | None = None,
) -> Path:
    """Write report.md and the four plots into `out_dir` as one set; returns report.md's path. Cells may
    be numbers or text (as read from the CSV); `reproduce(row)` gives a run's command (default
    `run_command`)."""
    out = Path(out_dir)
    rows = list(rows)
    with StagedSet([out / name for name in REPORT_FILES]) as staged:
        md, cdf, success, rate, speed = staged.temps
        md.write_text(report_markdown(rows, meta, reproduce or run_command), encoding="utf-8")
        plot_cdf(rows, cdf)
        plot_success(rows, success)
        plot_axis(rows, "rate", "Hz", rate)
        plot_axis(rows, "speed", "m/s", speed)
        return staged.commit()[0]


def report_file(
    results_path: str | Path, out_dir: str | Path, reproduce: Callable[[Row], str] | None = None
) -> Path:
    """The report of a results table (.csv or .parquet, read by `results.read_rows`) into `out_dir`."""
    from kr5sim.app.sweep import results  # lazily: the report of given rows needs no results module

    meta, rows = results.read_rows(results_path)
    return write_report(rows, meta, out_dir, reproduce)
