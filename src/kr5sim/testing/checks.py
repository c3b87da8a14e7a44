"""`assert_tracks`: a run's tracking error against limits, failing with its worst moment; and
`random_lines`, a seeded sweep of reachable straight paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kr5sim.checks import instance, real
from kr5sim.errors import Kr5simError
from kr5sim.files import atomic_path
from kr5sim.kinematics import KR5
from kr5sim.planning import CartesianPath, line, plan, sample
from kr5sim.sim import SimLog


class TrackingFailure(AssertionError):
    """A run tracked worse than asked: `worst` is the index of its worst logged step."""

    def __init__(self, message: str, worst: int, plot: Path | None) -> None:
        super().__init__(message)
        self.worst, self.plot = worst, plot


def assert_tracks(
    log: SimLog, max_mm: float, rms_mm: float | None = None, plot_dir: str | Path | None = None
) -> None:
    """Fail (TrackingFailure) unless the run's TCP stayed within `max_mm` of its path at every logged
    step (and, if given, its rms error is within `rms_mm`) [mm]. The message gives the worst moment:
    time, control tick, error, desired and reached TCP positions; with `plot_dir` a plot of the error
    over the run, the worst moment marked, is saved there and named in the message."""
    instance(log, SimLog, "log", "from kr5sim.run or kr5sim.simulate")
    limit = real(max_mm, "max_mm", positive=True)
    rms_limit = None if rms_mm is None else real(rms_mm, "rms_mm", positive=True)
    err = log.pos_err_mm
    worst = int(np.argmax(err))
    rms = float(np.sqrt(np.mean(err**2)))
    if err[worst] <= limit and (rms_limit is None or rms <= rms_limit):
        return
    plot = None if plot_dir is None else _plot(log, worst, limit, Path(plot_dir))
    desired, reached = log.desired_pos[worst] * 1e3, log.ee_pos[worst] * 1e3
    lines = [
        f"{log.summary['path']} ({log.summary['planner']}, {log.summary['rate_hz']:g} Hz): tracking error"
        f" {err[worst]:.4g} mm at t = {log.t[worst]:.4f} s (tick {int(log.tick[worst])}, logged step"
        f" {worst}); limit {limit:g} mm; rms {rms:.4g} mm"
        + ("" if rms_limit is None else f" (limit {rms_limit:g})"),
        f"  desired TCP [mm]  {np.array2string(desired, precision=2)}",
        f"  reached TCP [mm]  {np.array2string(reached, precision=2)}",
        f"  over the limit at {int((err > limit).sum())} of {len(err)} logged steps",
    ]
    if plot is not None:
        lines.append(f"  plot: {plot}")
    raise TrackingFailure("\n".join(lines), worst, plot)


def _plot(log: SimLog, worst: int, limit: float, folder: Path) -> Path:
    """The error over the run with the limit and the worst moment, as a PNG in `folder`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"tracking_{log.summary['path']}_{log.summary['planner']}.png".replace(" ", "_")
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(log.t, log.pos_err_mm, lw=1, label="TCP error")
    ax.axhline(limit, color="red", lw=1, ls="--", label=f"limit {limit:g} mm")
    ax.plot(
        log.t[worst], log.pos_err_mm[worst], "o", color="red", label=f"worst {log.pos_err_mm[worst]:.3g} mm"
    )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [mm]")
    ax.legend(loc="upper right")
    fig.tight_layout()
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)
    return target


def random_lines(
    n: int, seed: int, robot: KR5 | None = None, length: float = 0.3, speed: float = 0.25
) -> list[CartesianPath]:
    """`n` straight paths of `length` [m] at `speed` [m/s], seeded: each starts at the TCP of random
    joint angles inside the limits, runs in a random direction with the orientation held, and is kept
    only if the analytic IK follows it inside the limits, away from singularities, on one branch and
    within the joints' speeds (planned at 25 Hz)."""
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
