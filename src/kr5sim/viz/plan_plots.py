"""PNG plots of a plan (`plot_plan`: the planner's own error per sample, branch changes, singular
samples, joint speeds and angles against the KR5's limits) and of several runs of one task
(`plot_errors`: their tracking errors on shared axes). Drawn as in `kr5sim.viz.plots`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance
from kr5sim.errors import InputError
from kr5sim.kinematics import read_model_facts
from kr5sim.planning import Plan
from kr5sim.sim import SimLog
from kr5sim.viz.plots import (
    angle_panel,
    check_plot_target,
    mark_worst,
    new_figure,
    outside_legend,
    plain,
    range_fraction,
    ratio_panel,
    rug,
    save,
    worst_step,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Array = NDArray[np.float64]

FLOOR_MM = 1e-16  # [mm] exact zeros are drawn at this floor on the log scale (as the paper report does)
BRANCH_COLOUR = "tab:olive"
SINGULAR_COLOUR = "black"


@dataclass(frozen=True)
class PlanSeries:
    """What `plot_plan` draws per sample (N of them): t [s], the planner's own errors [mm, deg],
    the samples with a branch change and the singular ones, joint speed / max speed (N, 6), angles
    as range fractions (N, 6), the limits and the worst sample (the largest position error)."""

    t: Array
    pos_mm: Array
    ori_deg: Array
    branch_changes: NDArray[np.int_]
    singular: NDArray[np.int_]
    speed: Array
    angle: Array
    limits_deg: Array
    max_speed_deg_s: Array
    worst: int


def plan_series(plan: Plan) -> PlanSeries:
    """The series of `plot_plan`."""
    facts = read_model_facts()
    return PlanSeries(
        t=plan.samples.t,
        pos_mm=plan.pos_error * 1e3,
        ori_deg=np.degrees(plan.ori_error),
        branch_changes=np.flatnonzero(plan.branch_change),
        singular=np.flatnonzero(plan.singular),
        speed=plan.joint_speed / plan.max_speed,
        angle=range_fraction(plan.q, facts.joint_limits),
        limits_deg=np.degrees(facts.joint_limits),
        max_speed_deg_s=np.degrees(plan.max_speed),
        worst=worst_step(plan.pos_error),
    )


def plan_error_panel(ax: Axes, s: PlanSeries) -> None:
    """The planner's own position [mm] and orientation [deg] errors on a log scale, singular samples
    as rug marks, the worst sample annotated."""
    t, k = s.t, s.worst
    marker = "." if len(t) <= 400 else None
    for values, colour, width, label in (
        (s.pos_mm, "tab:blue", 1.2, "position error [mm]"),
        (s.ori_deg, "tab:orange", 1.0, "orientation error [deg]"),
    ):
        ax.semilogy(t, np.maximum(values, FLOOR_MM), color=colour, lw=width, marker=marker, ms=3, label=label)
    rug(ax, t[s.singular], f"singular samples ({len(s.singular)})", color=SINGULAR_COLOUR, ms=9, mew=1.2)
    top = max(float(np.nanmax(s.pos_mm)), float(np.nanmax(s.ori_deg)), 1e-9)
    ax.set_ylim(FLOOR_MM / 10, top * 30)
    ax.set_ylabel(f"planner's own error\n[mm, deg] (0 drawn at {FLOOR_MM:g})")
    mark_worst(
        ax,
        float(t[k]),
        max(float(s.pos_mm[k]), FLOOR_MM),
        f"max {s.pos_mm[k]:.3g} mm at sample {k}\nt = {t[k]:.3f} s",
    )


def mark_branch_changes(axes: list[Axes], t: Array, rows: NDArray[np.int_]) -> None:
    """A dashed vertical line at each sample whose branch differs from the one before, in every panel."""
    if not len(rows):
        axes[0].plot([], [], color=BRANCH_COLOUR, ls="--", lw=1.1, label="branch changes (0)")
    for ax in axes:
        for n, row in enumerate(rows):
            label = f"branch changes ({len(rows)})" if ax is axes[0] and n == 0 else None
            ax.axvline(float(t[row]), color=BRANCH_COLOUR, ls="--", lw=1.1, label=label)


def plan_title(plan: Plan, title: str | None) -> str:
    """The plan's setup and headline numbers (after `title`, if given)."""
    s = plan.summary()
    criterion = f" ({s['criterion']})" if s["criterion"] else ""
    setup = (
        f"plan of {s['path'] or 'samples'}: {s['planner']}{criterion}, {s['task']} task,"
        f" {s['samples']} samples over {s['duration_s']:.3g} s, starts in branch {s['start_branch']}"
    )
    numbers = (
        f"own error max {s['pos_err_max_mm']:.3g} mm, {s['ori_err_max_deg']:.3g} deg;"
        f" {s['branch_changes']} branch changes, {s['singular_samples']} singular,"
        f" {s['limit_violations']} outside the limits, {s['infeasible_steps']} too fast"
        f" (speed ratio max {s['speed_ratio_max']:.2f})"
    )
    return "\n".join(([title] if title else []) + [setup, numbers])


def plan_figure(plan: Plan, title: str | None = None) -> Figure:
    """The figure of `plot_plan` (for tests and callers that add to it)."""
    s = plan_series(plan)
    fig, axes = new_figure([3.0, 2.4, 2.4])
    plan_error_panel(axes[0], s)
    speeds = [f"joint {j + 1}: {v:.0f} deg/s" for j, v in enumerate(s.max_speed_deg_s)]
    ratio_panel(axes[1], s.t, s.speed, speeds, s.worst, "joint speeds")
    axes[1].set_ylabel("step's joint speed\n/ max speed")
    mark_branch_changes(axes, s.t, s.branch_changes)
    angle_panel(axes[2], s.t, s.angle, s.limits_deg, s.worst)
    axes[2].set_xlabel("time t [s]")
    outside_legend(axes[0])
    axes[0].set_xlim(float(s.t[0]), float(s.t[-1]) if len(s.t) > 1 else float(s.t[0]) + 1.0)
    fig.suptitle(plain(plan_title(plan, title)), fontsize=10)
    return fig


def plot_plan(plan: Plan, target: str | Path, title: str | None = None) -> Path:
    """The planner's own error, branch changes, singular samples, joint speeds and angles against the
    KR5's limits per sample, the worst sample marked, as a PNG at `target` (atomically).

    Args:
        plan: the plan
        target: the .png file
        title: a first line of the figure's title, above the set-up and headline numbers; None: none
    """
    instance(plan, Plan, "plan", "from kr5sim.plan")
    path = check_plot_target(target)
    return save(plan_figure(plan, title), path)


def rms(values: Array) -> float:
    """The root mean square of the finite values (0 if none)."""
    finite = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(finite**2))) if finite.size else 0.0


def errors_figure(logs: Sequence[SimLog], labels: Sequence[str], title: str | None = None) -> Figure:
    """The figure of `plot_errors` (checked inputs)."""
    fig, axes = new_figure([3.2, 2.6])
    for n, (log, label) in enumerate(zip(logs, labels, strict=True)):
        colour = f"C{n % 10}"
        for ax, values, unit in ((axes[0], log.pos_err_mm, "mm"), (axes[1], log.ori_err_deg, "deg")):
            peak = float(np.nanmax(values)) if np.isfinite(values).any() else 0.0
            ax.plot(
                log.t,
                values,
                color=colour,
                lw=1.2,
                alpha=0.9,
                label=plain(f"{label}: max {peak:.3g} {unit}, rms {rms(values):.3g} {unit}"),
            )
    axes[0].set_ylabel("position error [mm]")
    axes[1].set_ylabel("orientation error [deg]")
    axes[1].set_xlabel("time t [s]")
    for ax in axes:
        ax.set_ylim(bottom=0.0)
        outside_legend(ax)
    axes[0].set_xlim(min(float(log.t[0]) for log in logs), max(float(log.t[-1]) for log in logs))
    paths = sorted({str(log.summary.get("path", "?")) for log in logs})
    lines = ([title] if title else []) + [f"tracking error of {len(logs)} runs of {', '.join(paths)}"]
    fig.suptitle(plain("\n".join(lines)), fontsize=10)
    return fig


def plot_errors(
    logs: Sequence[SimLog], labels: Sequence[str], target: str | Path, title: str | None = None
) -> Path:
    """The position and orientation errors of several runs of one task on shared axes, one colour per
    run, each run's max and rms in the legend, as a PNG at `target` (atomically).

    Args:
        logs: the runs
        labels: their names, one per run
        target: the .png file
        title: a first line of the figure's title, above the paths' names; None: none
    """
    logs, labels = list(logs), list(labels)
    if not logs:
        raise InputError("give at least one run to plot", arg="logs")
    for log in logs:
        instance(log, SimLog, "logs", "from kr5sim.simulate or kr5sim.run")
        if not len(log):
            raise InputError("a log has no steps to plot", arg="logs")
    if len(labels) != len(logs) or not all(isinstance(label, str) for label in labels):
        raise InputError(
            f"give one label (a str) per run: {len(logs)} runs, {len(labels)} labels", arg="labels"
        )
    path = check_plot_target(target)
    return save(errors_figure(logs, labels, title), path)
