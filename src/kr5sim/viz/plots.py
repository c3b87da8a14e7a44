"""PNG plots of a simulated run (`plot_run`: tracking error, joint angles, speeds and torques against
the KR5's limits) and the drawing kit `plan_plots` shares (a plan's plot, several runs' errors).
Matplotlib's Agg canvas on a `Figure` of its own (no pyplot state), written atomically.

The limits are the ones the run's summary is measured against: the joint ranges and maximum speeds
of the KR5's MJCF (`read_model_facts`) and the drive torque limits in the summary (`torque_limit_nm`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance
from kr5sim.errors import InputError
from kr5sim.files import atomic_path, check_output
from kr5sim.kinematics import read_model_facts
from kr5sim.sim import SPEED_TOLERANCE, SimLog

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Array = NDArray[np.float64]

DPI = 100  # [px per inch] of the PNGs
WIDTH_IN = 12.0  # [in] figure width: 1200 px
JOINT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:cyan")
LIMIT_COLOUR = "tab:red"  # the limit lines (no joint is drawn in red)
WORST_COLOUR = "#cc00cc"  # the worst moment's vertical line (no data is drawn in magenta)
TWIN_LABEL_PT = 64  # [pt] the twin axis' tick labels and label, right of the error panel
MOST_TICK_MARKS = 150  # more control ticks than this: every n-th is marked
PLOT_BUCKETS = 4000  # a longer log is drawn from buckets of rows: each keeps its first row and extremes
LEGEND: dict[str, Any] = {
    "loc": "upper left",
    "bbox_to_anchor": (1.0, 1.0),
    "fontsize": 8,
    "borderaxespad": 0.0,
}


def check_plot_target(target: str | Path) -> Path:
    """The PNG file to write, checked (a name ending in .png, not a folder), else InputError (arg="plot").

    Args:
        target: the file's name
    """
    return check_output(target, ".png", "plot")


def worst_step(values: Array) -> int:
    """The index of the largest finite value (0 if none is finite)."""
    finite = np.where(np.isfinite(values), values, -np.inf)
    return int(np.argmax(finite)) if finite.size else 0


def tick_starts(tick: NDArray[np.int_]) -> NDArray[np.int_]:
    """The rows where a new control tick takes effect (the first row, and each change of `tick`)."""
    return np.flatnonzero(np.r_[True, tick[1:] != tick[:-1]]) if len(tick) else np.zeros(0, np.int_)


def thinned(rows: NDArray[np.int_], most: int = MOST_TICK_MARKS) -> tuple[NDArray[np.int_], int]:
    """At most `most` of `rows`, evenly every n-th; returns them and n."""
    every = max(1, -(-len(rows) // most))
    return rows[::every], every


def range_fraction(q: Array, limits: Array) -> Array:
    """Joint angles (M, 6) [rad] as fractions of their ranges (6, 2): 0 the lower limit, 1 the upper."""
    lo, hi = limits[:, 0], limits[:, 1]
    return (np.asarray(q) - lo) / (hi - lo)


def ratio(values: Array, limit: Any, m: int) -> Array | None:
    """|values| / limit per joint, (m, 6); None where either is missing or of the wrong shape."""
    values, limit = np.asarray(values, dtype=np.float64), np.asarray(limit, dtype=np.float64)
    if (
        values.shape != (m, 6)
        or not np.isfinite(values).any()
        or limit.shape != (6,)
        or not (limit > 0).all()
    ):
        return None
    return np.abs(values) / limit  # type: ignore[no-any-return]


@dataclass(frozen=True)
class RunSeries:
    """What `plot_run` draws, per logged step (M of them): t [s], errors [mm, deg], the rows of the
    control ticks marked (every `tick_every`-th), angles as range fractions (M, 6), speeds and torques
    as ratios to their limits (M, 6; None if the log has none), the limits, and the worst step (the
    largest position error)."""

    t: Array
    pos_mm: Array
    ori_deg: Array
    planner_mm: Array
    tick_rows: NDArray[np.int_]
    tick_every: int
    angle: Array
    speed: Array | None
    torque: Array | None
    limits_deg: Array
    max_speed_deg_s: Array
    torque_limit_nm: Array  # (6,) [N m], NaN where the log has none
    worst: int


def run_series(log: SimLog) -> RunSeries:
    """The series of `plot_run` for a log with at least one step (a long log's rows `plotted_rows`)."""
    if not len(log):
        raise InputError("the log has no steps to plot", arg="log")
    facts = read_model_facts()
    torque_limit = log.summary.get("torque_limit_nm")
    ticks, every = thinned(tick_starts(log.tick))
    worst = worst_step(log.pos_err_mm)
    keep = plotted_rows(log, facts.max_speed, torque_limit, (ticks, [worst]))
    m = len(keep)
    torque = ratio(log.force[keep], torque_limit, m)
    return RunSeries(
        t=log.t[keep],
        pos_mm=log.pos_err_mm[keep],
        ori_deg=log.ori_err_deg[keep],
        planner_mm=log.planner_err_mm[keep],
        tick_rows=np.searchsorted(keep, ticks),
        tick_every=every,
        angle=range_fraction(log.q[keep], facts.joint_limits),
        speed=ratio(log.qdot[keep], facts.max_speed, m),
        torque=torque,
        limits_deg=np.degrees(facts.joint_limits),
        max_speed_deg_s=np.degrees(facts.max_speed),
        torque_limit_nm=np.full(6, np.nan) if torque is None else np.asarray(torque_limit, dtype=np.float64),
        worst=int(np.searchsorted(keep, worst)),
    )


def plotted_rows(
    log: SimLog, max_speed: Array, torque_limit: Any, also: Sequence[Any] = (), buckets: int = PLOT_BUCKETS
) -> NDArray[np.int_]:
    """The rows a plot draws: all of a log of at most 3 x `buckets` rows; of a longer one, `buckets`
    even buckets, each with its first row and the rows of its largest position and orientation
    error, speed and torque ratio and each joint's smallest and largest angle (so every peak and
    limit the full log reaches is drawn), and the rows `also` names. The log is read a bucket at a
    time: a plot's memory does not grow with the run (the curves have at most ~17 points a bucket)."""
    m = len(log)
    if m <= 3 * buckets:
        return np.arange(m)
    edges = np.linspace(0, m, buckets + 1).astype(np.int_)
    limit = np.asarray(torque_limit, dtype=np.float64) if torque_limit is not None else None
    torques = limit is not None and limit.shape == (6,) and bool((limit > 0).all())
    keep = [edges[:-1], np.array([m - 1]), *(np.asarray(rows, dtype=np.int_) for rows in also)]
    for lo, hi in itertools.pairwise(edges):
        q = np.asarray(log.q[lo:hi])
        speed = (np.abs(np.asarray(log.qdot[lo:hi])) / max_speed).max(axis=1)
        peaks = [
            worst_step(np.asarray(log.pos_err_mm[lo:hi])),
            worst_step(np.asarray(log.ori_err_deg[lo:hi])),
            worst_step(speed),
            *(worst_step(-q[:, j]) for j in range(6)),
            *(worst_step(q[:, j]) for j in range(6)),
        ]
        if torques:
            peaks.append(worst_step((np.abs(np.asarray(log.force[lo:hi])) / limit).max(axis=1)))
        keep.append(lo + np.asarray(peaks, dtype=np.int_))
    return np.unique(np.concatenate(keep))


def new_figure(heights: Sequence[float]) -> tuple[Figure, list[Axes]]:
    """A figure (no pyplot) with a column of panels sharing the x axis, `heights` [in] each."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH_IN, sum(heights) + 0.9), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(heights), 1, sharex=True, gridspec_kw={"height_ratios": list(heights)})
    axes_list = list(np.atleast_1d(axes))
    for ax in axes_list:
        ax.grid(True, alpha=0.3)
    return fig, axes_list


def save(fig: Figure, target: Path) -> Path:
    """Write the figure as a PNG at `target` atomically (checked already), then free it."""
    try:
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png", dpi=DPI)
    finally:
        fig.clear()
    return target


def outside_legend(ax: Axes, entries: tuple[list[Any], list[str]] | None = None, gap_pt: float = 8.0) -> None:
    """The panel's legend (its own `entries` if None) `gap_pt` [pt] to the right of it."""
    from matplotlib.transforms import offset_copy

    beyond = offset_copy(ax.transAxes, cast("Figure", ax.figure), x=gap_pt, units="points")
    entries = ax.get_legend_handles_labels() if entries is None else entries
    ax.legend(*entries, bbox_transform=beyond, **LEGEND)


def mark_worst(ax: Axes, x: float, y: float | None, text: str) -> None:
    """The worst moment's vertical line at `x`, with `text` beside the value `y` (None: at the top)."""
    lo, hi = ax.get_xlim()
    left = (x - lo) > 0.3 * (hi - lo)  # the text left of the line, unless it is near the left edge
    ax.axvline(x, color=WORST_COLOUR, lw=1.4, zorder=4)
    box = {"boxstyle": "round,pad=0.2", "fc": "white", "ec": WORST_COLOUR, "alpha": 0.85}
    kw: dict[str, Any] = {"color": WORST_COLOUR, "fontsize": 8, "zorder": 5, "bbox": box}
    kw |= {"ha": "right" if left else "left", "textcoords": "offset points"}
    if y is None or not np.isfinite(y):
        at = ax.get_xaxis_transform()
        ax.annotate(text, (x, 0.96), xycoords=at, xytext=(-8 if left else 8, 0), va="top", **kw)
        return
    ax.plot([x], [y], "o", ms=4, color=WORST_COLOUR, zorder=5)
    ax.annotate(text, (x, y), xytext=(-8 if left else 8, 6), va="bottom", **kw)


def rug(ax: Axes, x: Array, label: str, **style: Any) -> None:
    """Short marks at `x` along the bottom of the panel (a legend entry only where `x` is empty)."""
    # an empty line in axes coordinates on a log axis collapses the layout: plain then, in the legend
    at = {"transform": ax.get_xaxis_transform(), "clip_on": False} if len(x) else {}
    ax.plot(x, np.zeros(len(x)), "|", label=label, **(style | at))


def angle_panel(ax: Axes, t: Array, angle: Array, limits_deg: Array, worst: int) -> None:
    """Joint angles as fractions of their ranges (their limits in the legend), the limits at 0 and 1,
    the joint nearest a limit at the worst moment annotated."""
    for j, (lo, hi) in enumerate(limits_deg):
        ax.plot(
            t, angle[:, j], color=JOINT_COLOURS[j], lw=1.1, label=f"joint {j + 1}: {lo:.0f} .. {hi:.0f} deg"
        )
    for y in (0.0, 1.0):
        ax.axhline(y, color=LIMIT_COLOUR, ls="--", lw=1.2, label="limits" if y else None)
    ax.set_ylim(min(-0.08, float(angle.min()) - 0.05), max(1.08, float(angle.max()) + 0.05))
    ax.set_ylabel("angle in its range\n(0 lower, 1 upper limit)")
    j = int(np.argmin(np.minimum(angle[worst], 1.0 - angle[worst])))
    mark_worst(ax, float(t[worst]), float(angle[worst, j]), f"{angle[worst, j]:.2f} (joint {j + 1})")
    outside_legend(ax)


def ratio_panel(ax: Axes, t: Array, series: Array | None, labels: list[str], worst: int, what: str) -> None:
    """Six joint ratios against their limit line at 1, the worst moment's largest ratio annotated."""
    if series is None:
        ax.text(0.5, 0.5, f"no {what} in this log", transform=ax.transAxes, ha="center", va="center")
        mark_worst(ax, float(t[worst]), None, "worst")
        return
    for j in range(6):
        ax.plot(t, series[:, j], color=JOINT_COLOURS[j], lw=1.1, label=labels[j])
    ax.axhline(1.0, color=LIMIT_COLOUR, ls="--", lw=1.2, label="limit")
    ax.set_ylim(0.0, max(1.2, float(np.nanmax(series)) * 1.08))
    j = int(np.nanargmax(series[worst])) if np.isfinite(series[worst]).any() else 0
    mark_worst(ax, float(t[worst]), float(series[worst, j]), f"{series[worst, j]:.2f} (joint {j + 1})")
    outside_legend(ax)


def error_panel(ax: Axes, s: RunSeries) -> None:
    """Position error [mm] (left) and orientation error [deg] (twin right axis), control ticks as
    rug marks, the planner's own error at each tick, the worst moment annotated."""
    t, k = s.t, s.worst
    ax.plot(t, s.pos_mm, color="tab:blue", lw=1.3, label="position error [mm]")
    planned = np.isfinite(s.planner_mm)
    ax.plot(t[planned], s.planner_mm[planned], ".", color="0.35", ms=3, label="planner's own error [mm]")
    every = "" if s.tick_every == 1 else f" (1 in {s.tick_every})"
    rug(ax, t[s.tick_rows], f"control ticks{every}", color="0.45", ms=7, mew=0.8)
    ax.set_ylabel("position error [mm]", color="tab:blue")
    ax.set_ylim(0.0, max(1e-9, float(np.nanmax(s.pos_mm))) * 1.15)
    twin = ax.twinx()
    twin.plot(t, s.ori_deg, color="tab:orange", lw=0.9, alpha=0.75, label="orientation error [deg]")
    ax.set_zorder(twin.get_zorder() + 1)  # the position error over the orientation error
    ax.patch.set_visible(False)
    twin.set_ylabel("orientation error [deg]", color="tab:orange")
    twin.set_ylim(0.0, max(1e-9, float(np.nanmax(s.ori_deg))) * 1.15)
    text = f"max {s.pos_mm[k]:.3g} mm, {s.ori_deg[k]:.2g} deg\nat t = {t[k]:.3f} s"
    mark_worst(ax, float(t[k]), float(s.pos_mm[k]), text)
    (lines, names), more = ax.get_legend_handles_labels(), twin.get_legend_handles_labels()
    outside_legend(ax, (lines + more[0], names + more[1]), TWIN_LABEL_PT)


def run_title(summary: Any, title: str | None) -> str:
    """The run's setup and headline numbers (after `title`, if given)."""
    s = dict(summary)
    criterion = f" ({s['criterion']})" if s.get("criterion") else ""
    setup = (
        f"{s.get('path', '?')}: {s.get('planner', '?')}{criterion}, controller {s.get('controller', '?')},"
        f" servo {s.get('servo', '?')}, {s.get('rate_hz', float('nan')):g} Hz, {s.get('interp', '?')}"
    )
    numbers = (
        f"position error max {s.get('pos_err_max_mm', float('nan')):.3g} mm"
        f" (rms {s.get('pos_err_rms_mm', float('nan')):.3g}),"
        f" orientation max {s.get('ori_err_max_deg', float('nan')):.3g} deg;"
        f" peak speed {s.get('joint_speed_peak_ratio', float('nan')):.2f}x,"
        f" torque {s.get('torque_peak_ratio', float('nan')):.2f}x the limits"
    )
    stopped = f"\nstopped: {s['stopped']}" if s.get("stopped") else ""
    return plain("\n".join(([title] if title else []) + [setup, numbers]) + stopped)


def plain(text: str) -> str:
    """`text` as matplotlib draws it literally (a "$" in a user's name or label is not maths)."""
    return text.replace("$", r"\$")


def run_figure(log: SimLog, title: str | None = None) -> Figure:
    """The figure of `plot_run` (for tests and callers that add to it)."""
    s = run_series(log)
    fig, axes = new_figure([3.0, 2.2, 2.2, 2.2])
    end = log.summary.get("path_duration_s")
    if end is not None and s.t[0] < end < s.t[-1]:  # settling after
        for ax in axes:
            ax.axvline(end, color="0.3", ls=":", lw=1.0, label="path ends" if ax is axes[0] else None)
    error_panel(axes[0], s)
    angle_panel(axes[1], s.t, s.angle, s.limits_deg, s.worst)
    speeds = [f"joint {j + 1}: {v:.0f} deg/s" for j, v in enumerate(s.max_speed_deg_s)]
    ratio_panel(axes[2], s.t, s.speed, speeds, s.worst, "joint speeds")
    axes[2].axhline(SPEED_TOLERANCE, color=LIMIT_COLOUR, ls=":", lw=1.0, label="the run stops")
    axes[2].set_ylabel("|speed| / max speed")
    outside_legend(axes[2])
    limits = [f"joint {j + 1}: {v:g} N m" for j, v in enumerate(s.torque_limit_nm)]
    ratio_panel(axes[3], s.t, s.torque, limits, s.worst, "torques (or their limits)")
    axes[3].set_ylabel("|torque| / drive limit")
    axes[3].set_xlabel("time t [s]")
    axes[0].set_xlim(float(s.t[0]), float(s.t[-1]))
    fig.suptitle(run_title(log.summary, title), fontsize=10)
    return fig


def plot_run(log: SimLog, target: str | Path, title: str | None = None) -> Path:
    """The run's tracking error, joint angles, speeds and torques against the KR5's limits over time,
    the worst moment (largest position error) marked in each, as a PNG at `target` (atomically).

    Args:
        log: the run
        target: the .png file
        title: a first line of the figure's title, above the set-up and headline numbers; None: none
    """
    instance(log, SimLog, "log", "from kr5sim.simulate or kr5sim.run")
    path = check_plot_target(target)
    return save(run_figure(log, title), path)
