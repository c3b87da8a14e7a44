"""`assert_tracks`: a run's tracking error against limits, failing with its worst moment; `random_lines`,
a seeded sweep of reachable straight paths."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from kr5sim.checks import instance, real
from kr5sim.errors import Kr5simError
from kr5sim.files import SAFE_NAME_LENGTH, atomic_path, inside, safe_name
from kr5sim.kinematics import KR5
from kr5sim.planning import CartesianPath, line, plan, sample
from kr5sim.sim import SimLog


class TrackingFailure(AssertionError):
    """A run tracked worse than asked: `worst` is the index of its worst logged step, `controller` what
    drove the run (`precomputed`: the planner's targets), `plot` the plot written (or None).

    Args:
        message: the failure's message
        worst: the index of the worst logged step
        plot: the plot written, or None
        controller: what drove the run
    """

    def __init__(self, message: str, worst: int, plot: Path | None, controller: str = "precomputed") -> None:
        super().__init__(message)
        self.worst, self.plot, self.controller = worst, plot, controller


def current_test() -> str | None:
    """The node id of the pytest test running now (pytest's PYTEST_CURRENT_TEST), else None."""
    current = os.environ.get("PYTEST_CURRENT_TEST")
    if not current:
        return None
    node, _, stage = current.rpartition(" ")
    return node if stage.startswith("(") and node else current


def driven_by(summary: Any) -> str:
    """Who set a run's joint targets in words: "analytic" for a plan, or "controller 'NAME' in the
    loop, started by analytic" (from the summary's `planner` and `controller`)."""
    controller = summary.get("controller", "precomputed")
    if controller == "precomputed":
        return str(summary["planner"])
    return f"controller {controller!r} in the loop, started by {summary['planner']}"


def assert_tracks(
    log: SimLog, max_mm: float, rms_mm: float | None = None, plot_dir: str | Path | None = None
) -> None:
    """Fail (TrackingFailure) unless the run's TCP stayed within `max_mm` of its path at every logged
    step (and, if given, its rms error is within `rms_mm`) [mm]. The message gives the worst moment:
    time, control tick, error, desired and reached TCP positions; with `plot_dir` a plot of the error
    over the run, the worst moment marked, is saved there and named in the message (its file name
    from the path and the planner or controller, made safe by `safe_name`; its title names the pytest
    test, the path and what drove the run).

    Args:
        log: the run's log (`kr5sim.run`, `kr5sim.simulate`)
        max_mm: the largest position error allowed at any logged step [mm]
        rms_mm: the largest rms position error allowed [mm]; None: not checked
        plot_dir: the folder for the failure's plot; None: no plot

    Raises:
        TrackingFailure: the run tracked worse than asked.
    """
    __tracebackhide__ = True  # pytest shows the caller's line, not this function's
    instance(log, SimLog, "log", "from kr5sim.run or kr5sim.simulate")
    limit = real(max_mm, "max_mm", positive=True)
    rms_limit = None if rms_mm is None else real(rms_mm, "rms_mm", positive=True)
    err = log.pos_err_mm
    worst = int(np.argmax(err))
    rms = float(np.sqrt(np.mean(err**2)))
    if err[worst] <= limit and (rms_limit is None or rms <= rms_limit):
        return
    controller = str(log.summary.get("controller", "precomputed"))
    plot, unplotted = None, ""
    if plot_dir is not None:
        try:
            plot = _plot(log, worst, limit, Path(plot_dir))
        except Exception as exc:  # the tracking failure is the news, not a plot that could not be made
            unplotted = f"  plot: not written ({type(exc).__name__}: {exc})"
    desired, reached = log.desired_pos[worst] * 1e3, log.ee_pos[worst] * 1e3
    lines = [
        f"{log.summary['path']} ({driven_by(log.summary)}, {log.summary['rate_hz']:g} Hz): tracking error"
        f" {err[worst]:.4g} mm at t = {log.t[worst]:.4f} s (tick {int(log.tick[worst])}, logged step"
        f" {worst}); limit {limit:g} mm; rms {rms:.4g} mm"
        + ("" if rms_limit is None else f" (limit {rms_limit:g})"),
        f"  desired TCP [mm]  {np.array2string(desired, precision=2)}",
        f"  reached TCP [mm]  {np.array2string(reached, precision=2)}",
        f"  over the limit at {int((err > limit).sum())} of {len(err)} logged steps",
    ]
    if plot is not None:
        lines.append(f"  plot: {plot}")
    elif unplotted:
        lines.append(unplotted)
    raise TrackingFailure("\n".join(lines), worst, plot, controller)


def plot_name(summary: Any) -> str:
    """The file name of a run's tracking plot: tracking_PATH_PLANNER.png, or tracking_PATH_CONTROLLER.png
    for a controller in the loop, made safe (`safe_name`)."""
    controller = summary.get("controller", "precomputed")
    driver = summary["planner"] if controller == "precomputed" else controller
    return safe_name(f"tracking_{summary['path']}_{driver}", SAFE_NAME_LENGTH - 4) + ".png"


def plot_title(summary: Any, test: str | None) -> str:
    """The tracking plot's title: the pytest test (if one is running), then the path and its driver."""
    controller = summary.get("controller", "precomputed")
    driver = f"planner {summary['planner']}"
    if controller != "precomputed":
        driver = f"controller {controller!r} (started by {driver})"
    run = f"path {summary['path']!r}, {driver}"
    return run if test is None else f"{test}\n{run}"


def _plot(log: SimLog, worst: int, limit: float, folder: Path) -> Path:
    """The error over the run with the limit and the worst moment, as a PNG in `folder` (its title
    also in the PNG's "Title" text)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    target = inside(folder, plot_name(log.summary), "plot_dir")
    folder.mkdir(parents=True, exist_ok=True)
    title = plot_title(log.summary, current_test())
    fig, ax = plt.subplots(figsize=(7, 3.4))
    try:
        _draw(ax, log, worst, limit, title)
        fig.tight_layout()
        with atomic_path(target) as tmp:
            fig.savefig(tmp, dpi=80, format="png", metadata={"Title": title})
    finally:
        plt.close(fig)
    return target


def _draw(ax: Any, log: SimLog, worst: int, limit: float, title: str) -> None:
    """The error curve, the limit, the worst moment and the title (user text, so "$" is no maths)."""
    from kr5sim.viz.plots import plain  # a $ in a name is text (the plotting layer loads when used)

    ax.set_title(plain(title), fontsize=8)
    ax.plot(log.t, log.pos_err_mm, lw=1, label="TCP error")
    ax.axhline(limit, color="red", lw=1, ls="--", label=f"limit {limit:g} mm")
    ax.plot(
        log.t[worst], log.pos_err_mm[worst], "o", color="red", label=f"worst {log.pos_err_mm[worst]:.3g} mm"
    )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [mm]")
    ax.legend(loc="best")


def random_lines(
    n: int, seed: int, robot: KR5 | None = None, length: float = 0.3, speed: float = 0.25
) -> list[CartesianPath]:
    """`n` straight paths of `length` [m] at `speed` [m/s], seeded: each starts at the TCP of random
    joint angles inside the limits, runs in a random direction with the orientation held, and is kept
    only if the analytic IK follows it inside the limits, away from singularities, on one branch and
    within the joints' speeds (planned at 25 Hz).

    Args:
        n: the number of paths
        seed: the random generator's seed
        robot: the arm; None: `KR5()`
        length: each line's length [m]
        speed: its Cartesian speed [m/s]
    """
    robot = robot or KR5()
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits.T
    paths: list[CartesianPath] = []
    while len(paths) < n:
        start = robot.fk(rng.uniform(lo + 0.2, hi - 0.2))
        step = rng.normal(size=3)
        end = start.copy()
        end[:3, 3] += length * step / np.linalg.norm(step)
        if end[2, 3] < 0.3:  # above the floor, with room for the arm
            continue
        path = line(start, end, speed, accel=1.0, name=f"random line {len(paths)} (seed {seed})")
        res = robot.ik(sample(path, steps=40).pose, check=False)
        if not res.within_limits.any(axis=1).all() or (res.singular & res.within_limits).any():
            continue
        try:  # followable on one branch, within the joints' speeds at 25 Hz
            planned = plan(robot, sample(path, rate=25), "analytic")
        except Kr5simError:
            continue
        if planned.feasible.all() and not planned.branch_change.any():
            paths.append(path)
    return paths
