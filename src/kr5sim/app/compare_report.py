"""A comparison's files (`write_comparison`): compare.mp4 (the runs side by side or overlaid),
errors.png (every run's error against time), compare.md and compare.json (the table) and report.html
(all of them on one page), written into a folder as one set."""

from __future__ import annotations

import html
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from kr5sim.app.compare import HEADER, Comparison, table_cells, table_rows
from kr5sim.app.html import Page, png_size
from kr5sim.files import StagedSet
from kr5sim.viz import DEFAULT_SIZE

PLOT, TABLE, JSON, PAGE, VIDEO = "errors.png", "compare.md", "compare.json", "report.html", "compare.mp4"
FILES = (PLOT, TABLE, JSON, PAGE)  # and VIDEO, unless there is no video


def table_markdown(comparison: Comparison) -> str:
    """The table in Markdown."""
    rows = [list(HEADER), ["---"] * len(HEADER), *table_cells(comparison)]
    cells = [[html.escape(c).replace("|", "\\|") for c in row] for row in rows]  # text, not markup
    return "\n".join("| " + " | ".join(row) + " |" for row in cells)


def comparison_json(comparison: Comparison) -> str:
    """{"path", "shared": {...}, "configs": [{"label", "options"}], "rows": [...], "summaries": [...]}
    as JSON (a payload or tool as its summary, a progress callback left out)."""
    configs = [{"label": c.label, "options": _jsonable(c.options)} for c in comparison.configs]
    out = {
        "path": comparison.path,
        "shared": _jsonable(comparison.shared),
        "configs": configs,
        "rows": table_rows(comparison),
        "summaries": [log.summary for log in comparison.logs],
    }
    return json.dumps(out, indent=2, allow_nan=False, default=str)


def _jsonable(options: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _value(v) for k, v in options.items() if k != "progress"}


def _value(v: Any) -> Any:
    if isinstance(v, str | int | float | bool | type(None)):
        return v
    if hasattr(v, "summary"):  # a Payload, a Tool
        return v.summary()
    if hasattr(v, "tolist"):  # an array: q_start
        return v.tolist()
    return str(v)


def write_comparison(
    comparison: Comparison,
    out_dir: str | Path,
    layout: str = "side",
    video: bool = True,
    progress: Any = None,
    size: tuple[int, int] = DEFAULT_SIZE,
    **render: Any,
) -> list[Path]:
    """Write `FILES` (and, with `video`, compare.mp4: see `write_comparison_video` for `layout` and the
    `render` options fps, size, camera, error_scale) into `out_dir` as one set; returns the paths.

    Args:
        comparison: `compare`'s result
        out_dir: the folder to write into
        layout: the video's layout, "side" or "overlay"
        video: write compare.mp4 too
        progress: called with the fraction of the video rendered, or None
        size: a pane's (width, height) with "side", the frame's with "overlay" [px]
        **render: the video's fps, camera, error_scale (`encode_comparison`)
    """
    from kr5sim.viz import encode_comparison, plot_errors, video_size  # the renderer loads when used

    out = Path(out_dir)
    earlier_video = not video and (out / JSON).is_file() and (out / VIDEO).is_file()  # a set of ours
    names = [*FILES, VIDEO] if video else list(FILES)
    with StagedSet([out / name for name in names]) as staged:
        temps = dict(zip(names, staged.temps, strict=True))
        plot_errors(comparison.logs, comparison.labels, temps[PLOT])
        temps[TABLE].write_text(
            f"# Comparison on {comparison.path}\n\n{table_markdown(comparison)}\n", "utf-8"
        )
        temps[JSON].write_text(comparison_json(comparison) + "\n", encoding="utf-8")
        if video:
            encode_comparison(
                comparison.logs,
                comparison.labels,
                temps[VIDEO],
                layout,
                size=size,
                progress=progress,
                name=out / VIDEO,
                **render,
            )
        frame = video_size(len(comparison.logs), layout, size) if video else None
        _page(comparison, temps[PLOT], layout, frame).write(temps[PAGE])
        written = staged.commit()
    if earlier_video:  # an earlier comparison's video (its compare.json was there) is not this one's
        (out / VIDEO).unlink(missing_ok=True)
    return written


def _page(comparison: Comparison, plot: Path, layout: str, frame: tuple[int, int] | None) -> Page:
    """report.html: the table, the video (of `frame` (width, height) [px], if any) and the plot."""
    page = Page(f"kr5sim compare: {comparison.path}")
    page.heading(f"Comparison on {comparison.path}", level=1)
    page.table(HEADER, table_cells(comparison))
    if frame is not None:
        width, height = frame
        where = "side by side" if layout == "side" else "overlaid (the first opaque, the others translucent)"
        page.video(VIDEO, width, height, caption=f"{', '.join(comparison.labels)}: {where}")
    page.image(
        PLOT,
        "tracking error against time, every run",
        *png_size(plot),
        caption="position and orientation error against time",
    )
    return page
