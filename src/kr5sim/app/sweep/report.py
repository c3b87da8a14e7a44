"""A sweep's report: per method its success rate and error spread, the failures by kind, the error against
rate and speed, the worst runs and their commands; Markdown, four PNGs (report_plots.py) and an HTML page
(report_html.py), written as one set."""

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
REPORT_FILES = ("report.md", *PLOTS, "report.html")
WORST = 10  # ok runs listed by their largest error
ERR = "pos_err_max_mm"
# the statuses, in the report's order, and their colours
COLOURS = {"ok": "tab:green", "unreachable": "tab:gray", "planning": "tab:olive", "collision": "tab:red",
           "infeasible": "tab:orange", "diverged": "tab:purple", "controller": "tab:brown",
           "input": "tab:pink", "error": "black"}  # fmt: skip
STATUSES = tuple(COLOURS)
HEADLINE_HEADER = ["method", "runs", "success %", "median [mm]", "p95 [mm]", "max [mm]", "median rms [mm]"]
METHODS_NOTE = (
    "Errors are the position error's maximum along each run [mm], over the runs that succeeded"
    " (status ok); p95 is numpy's linear percentile; rms is the median of the runs' rms errors."
)
AXES = (("rate", "Hz"), ("speed", "m/s"))
AXIS_NOTE = "Median max error [mm] of the ok runs."
WORST_NOTE = f"The {WORST} ok runs with the largest max error, then the first run of each failure."
NO_FAILURE, NO_AXIS = "No run failed.", "No run sets a {}."
ALT = {"cdf.png": "error CDF", "success.png": "success by status", "rate.png": "error against rate",
       "speed.png": "error against speed"}  # the plots' alt texts  # fmt: skip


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


def input_text(row: Row, key: str) -> str:
    """An input of the row as text; "" when not set ("", None, NaN, "none": the spec's no-payload)."""
    text = cell(row.get(key), numeric=key in NUMERIC_INPUTS)
    return "" if text.lower() == "none" else text


def status(row: Row) -> str:
    """The row's status; "missing" when absent."""
    return cell(row.get("status")) or "missing"


def method_label(row: Row) -> str:
    """planner, " (criterion)" when set, " + controller" when set."""
    crit, ctrl = input_text(row, "criterion"), input_text(row, "controller")
    label = input_text(row, "planner") or "?"
    return label + (f" ({crit})" if crit else "") + (f" + {ctrl}" if ctrl else "")


def run_command(row: Row) -> str:
    """`kr5sim run` with the row's inputs (only those that are set)."""
    words = ["kr5sim", "run"]
    for key in INPUTS:
        if input_text(row, key):
            words += [f"--{key}", shlex.quote(input_text(row, key))]
    return " ".join(words)


def _fmt(x: float, spec: str = ".4g") -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def ok_errors(rows: Sequence[Row], key: str = ERR) -> NDArray[np.float64]:
    """`key` over the ok runs among `rows`, NaNs left out."""
    x = np.array([number(r.get(key)) for r in rows if status(r) == "ok"], dtype=np.float64)
    return x[np.isfinite(x)]


def _median(x: NDArray[np.float64]) -> float:
    return float(np.median(x)) if x.size else float("nan")


def by_method(rows: Sequence[Row]) -> dict[str, list[Row]]:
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
    for label, group in by_method(rows).items():
        err, rms = ok_errors(group), ok_errors(group, "pos_err_rms_mm")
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
        for label, group in by_method(rows).items()
    }
    return kinds, counts


def axis_medians(rows: Sequence[Row], axis: str) -> tuple[list[float], dict[str, list[float]]]:
    """The values of `axis` (rate or speed) and per method the median max error of its ok runs at each."""
    values = sorted({v for v in (number(r.get(axis)) for r in rows) if math.isfinite(v)})
    return values, {
        label: [_median(ok_errors([r for r in group if number(r.get(axis)) == v])) for v in values]
        for label, group in by_method(rows).items()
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


def worst_table(rows: Sequence[Row], reproduce: Callable[[Row], str]) -> tuple[list[str], list[list[str]]]:
    """The worst runs' header and rows (`worst_runs`); a row's last cell is its command, `reproduce(row)`."""
    body = []
    for rank, row in enumerate(worst_runs(rows), 1):
        kind = status(row)
        inputs = ", ".join(f"{k} {input_text(row, k)}" for k in INPUTS[4:] if input_text(row, k))
        value = f"{_fmt(number(row.get(ERR)))} mm" if kind == "ok" else cell(row.get("message")) or "-"
        body.append([str(rank), cell(row.get("run_id")), kind, cell(row.get("path")), method_label(row),
                     inputs, value, reproduce(row)])  # fmt: skip
    return ["#", "run", "status", "path", "method", "inputs", "max error / message", "reproduce"], body


def failure_table(rows: Sequence[Row]) -> tuple[list[str], list[list[str]]]:
    """Per method its count of each failure (`failure_counts`) and their total; no rows if none failed."""
    kinds, counts = failure_counts(rows)
    body = [[label, *(str(c[k]) for k in kinds), str(sum(c.values()))] for label, c in counts.items()]
    return ["method", *kinds, "total"], body if kinds else []


def axis_table(rows: Sequence[Row], axis: str, unit: str) -> tuple[list[str], list[list[str]]]:
    """Per method the median max error [mm] at each value of `axis`; no rows if no run sets it."""
    values, medians = axis_medians(rows, axis)
    body = [[label, *map(_fmt, m)] for label, m in medians.items()]
    return ["method", *(f"{v:g} {unit}" for v in values)], body if values else []


def header_items(rows: Sequence[Row], meta: Mapping[str, Any], code: Callable[[str], str] = str) -> list[str]:
    """The report's first lines (spec, seed, runs, versions) as text, the spec's path through `code`."""
    wall = sum(w for w in (number(r.get("wall_s")) for r in rows) if math.isfinite(w))
    versions = ", ".join(f"{k} {cell(v)}" for k, v in meta.items() if k.endswith("version") and cell(v))
    return [
        f"spec: {code(cell(meta.get('spec')))} (digest {cell(meta.get('spec_digest')) or '-'})",
        f"seed: {cell(meta.get('seed'), numeric=True) or '-'}; results digest: {cell(meta.get('digest'))}",
        f"runs: {len(rows)}; wall time: {wall:.1f} s (the sum over runs)",
        *([f"versions: {versions}"] if versions else []),
    ]


def title(meta: Mapping[str, Any]) -> str:
    """The report's title: the sweep's name."""
    return f"Sweep {cell(meta.get('name')) or '(unnamed)'}"


def _md_table(table: tuple[list[str], list[list[str]]], empty: str) -> list[str]:
    return _table(*table) if table[1] else [empty]


def report_markdown(rows: Sequence[Row], meta: Mapping[str, Any], reproduce: Callable[[Row], str]) -> str:
    """The report as Markdown, linking the four plots."""
    header, worst = worst_table(rows, reproduce)
    worst = [[*r[:-1], f"`{r[-1]}`"] for r in worst]
    parts = [
        f"# {title(meta)}", "", *(f"- {item}" for item in header_items(rows, meta, lambda s: f"`{s}`")), "",
        "## Methods", "", METHODS_NOTE, "", *_table(HEADLINE_HEADER, headline_rows(rows)), "",
        f"![{ALT['cdf.png']}](cdf.png)", "",
        "## Failures", "", *_md_table(failure_table(rows), NO_FAILURE), "",
        f"![{ALT['success.png']}](success.png)", "",
    ]  # fmt: skip
    for axis, unit in AXES:
        parts += [f"## Error against {axis}", "", AXIS_NOTE, "",
                  *_md_table(axis_table(rows, axis, unit), NO_AXIS.format(axis)), "",
                  f"![{ALT[axis + '.png']}]({axis}.png)", ""]  # fmt: skip
    parts += ["## Worst runs", "", WORST_NOTE, "", *_table(header, worst, left=len(header))]
    return "\n".join(parts) + "\n"


def write_report(
    rows: Sequence[Row],
    meta: Mapping[str, Any],
    out_dir: str | Path,
    reproduce: Callable[[Row], str] | None = None,
) -> Path:
    """Write report.md, the four plots and report.html into `out_dir` as one set; returns report.md's
    path. Cells may be numbers or text (as read from the CSV); `reproduce(row)` gives a run's command
    (default `run_command`)."""
    from kr5sim.app.html import png_size
    from kr5sim.app.sweep import report_plots  # they build on this module's rows and tables
    from kr5sim.app.sweep.report_html import sweep_page

    out = Path(out_dir)
    rows, again = list(rows), reproduce or run_command
    with StagedSet([out / name for name in REPORT_FILES]) as staged:
        md, *plots, page = staged.temps
        md.write_text(report_markdown(rows, meta, again), encoding="utf-8")
        report_plots.plot_all(rows, *plots)
        sizes = {name: png_size(temp) for name, temp in zip(PLOTS, plots, strict=True)}
        page.write_text(sweep_page(rows, meta, again, sizes).render(), encoding="utf-8")
        return staged.commit()[0]


def report_file(
    results_path: str | Path, out_dir: str | Path, reproduce: Callable[[Row], str] | None = None
) -> Path:
    """The report of a results table (.csv or .parquet, read by `results.read_rows`) into `out_dir`."""
    from kr5sim.app.sweep import results  # lazily: the report of given rows needs no results module

    meta, rows = results.read_rows(results_path)
    return write_report(rows, meta, out_dir, reproduce)
