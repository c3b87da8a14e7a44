"""The run's monitor: when a simulation must stop, and why, in words with that step's numbers.

A run stops at the first physics step where the state is not finite, the end-effector is more than
`MAX_ERROR_MM` off the path (diverged), a joint runs faster than `SPEED_TOLERANCE` times the KR5's
maximum speed (infeasible), or MuJoCo raised a warning (it resets an unstable state). A run whose
drives saturate (a joint's torque reaching its limit) goes on, flagged in its summary. With a
controller in the loop (other than `precomputed`, the plan's targets) the message names it.

Why a run stops travels as a `Stop`, from here, the contact watch and the closed loop to the runner,
which raises its kind (`kr5sim.errors`) with the log.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import DivergedError, InfeasibleError, SimulationError

Array = NDArray[np.float64]

MAX_ERROR_MM = 100.0  # a run whose end-effector strays this far from the path has diverged
"""A run whose end-effector strays this far from the path has diverged [mm]."""
SPEED_TOLERANCE = 1.1  # a joint faster than this times the KR5's maximum speed is infeasible
"""A joint faster than this times the KR5's maximum speed is infeasible [-]."""
# MuJoCo clamps each joint's actuator torque to its limit exactly: a peak this close to it saturated
SATURATION_RATIO = 1.0 - 1e-9
DEFAULT_CONTROLLER = "precomputed"  # the plan's targets followed by the servos: the path is to blame


@dataclasses.dataclass(frozen=True)
class Stop:
    """Why a run stops: the error to raise (`kind`, a SimulationError subclass) with its message, the
    simulated time [s] and control tick it stopped at (None if not known) and the kind's own data."""

    kind: type[SimulationError]
    message: str
    t: float | None
    tick: int | None
    data: dict[str, Any] = dataclasses.field(default_factory=dict)

    def error(self, log: Any = None, written: tuple[Any, ...] = ()) -> SimulationError:
        """The exception to raise for it, carrying the run's log and the files written."""
        return self.kind(self.message, log, written, t=self.t, tick=self.tick, **self.data)


def check(  # noqa: PLR0913  (a chunk's columns and the run's limits, on the hot path)
    t: Array,
    qpos: Array,
    qvel: Array,
    err_mm: Array,
    mujoco_warnings: list[str],
    max_speed: Array,
    max_error_mm: float = MAX_ERROR_MM,
    speed_tolerance: float | None = SPEED_TOLERANCE,
    controller: str | None = None,
    ticks: NDArray[np.int_] | None = None,
) -> tuple[int, Stop] | None:
    """The first bad step of a chunk (row into its arrays) and why it stops there; None if all is well.

    Args:
        t: (n,) times [s]; qpos, qvel: (n, 6) [rad, rad/s]; err_mm: (n,) end-effector position error.
        mujoco_warnings: MuJoCo's warnings so far (as `Plant.warnings`); blamed on the chunk's last step,
            as exact as is known.
        max_speed: (6,) the KR5's joint speeds [rad/s].
        controller: the controller in the loop (None or `DEFAULT_CONTROLLER`: the plan's targets),
            named in the message as what to check first.
        ticks: (n,) the control tick in force at each step (for the `Stop`; None: not known).
    """
    ours = controller not in (None, DEFAULT_CONTROLLER)
    check_it = "; check the controller (or slow the path down)" if ours else ""
    blame = f" with controller {controller!r} in the loop{check_it}" if ours else ""
    found: list[tuple[int, Stop]] = []

    def stop(k: int, kind: type[SimulationError], message: str, **data: Any) -> None:
        tick = None if ticks is None else int(ticks[k])
        found.append((k, Stop(kind, message, float(t[k]), tick, data)))

    finite = np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1)
    if not finite.all():
        k = int(np.argmin(finite))
        stop(k, DivergedError, f"diverged: the simulation state is not finite at t = {t[k]:.3f} s{blame}")
    if mujoco_warnings:
        k = len(t) - 1
        warned = ", ".join(mujoco_warnings)
        stop(k, DivergedError, f"diverged: MuJoCo warnings by t = {t[k]:.3f} s: {warned}{blame}")
    off = err_mm > max_error_mm
    if off.any():
        k = int(np.argmax(off))
        what = (
            f"controller {controller!r} in the loop drove the end-effector" if ours else "the end-effector is"
        )
        stop(
            k,
            DivergedError,
            f"diverged: {what} {err_mm[k]:.1f} mm off the path at t = {t[k]:.3f} s"
            f" (limit {max_error_mm:g} mm){check_it}",
            error_mm=float(err_mm[k]),
        )
    if speed_tolerance is not None:
        fast = _too_fast(t, qvel, max_speed, speed_tolerance, controller if ours else None)
        if fast is not None:
            k, message, joint, ratio = fast
            stop(k, InfeasibleError, message, joint=joint, ratio=ratio)
    # the earliest row; at the same row, the first message in order (as the plain texts sorted before)
    return min(found, key=lambda found_at: (found_at[0], found_at[1].message)) if found else None


def _too_fast(
    t: Array, qvel: Array, max_speed: Array, tolerance: float, controller: str | None = None
) -> tuple[int, str, int, float] | None:
    """The first step where a joint exceeds `tolerance` times its maximum speed, its message naming the
    fastest (and the controller in the loop, if one is named), that joint (1-6) and its speed ratio."""
    ratio = np.abs(qvel) / max_speed
    over = (ratio > tolerance).any(axis=1)
    if not over.any():
        return None
    k = int(np.argmax(over))
    joint = int(np.argmax(ratio[k]))
    speed = f"{np.degrees(abs(qvel[k, joint])):.0f} deg/s at t = {t[k]:.3f} s"
    beyond = f"{ratio[k, joint]:.2f}x the KR5's maximum {np.degrees(max_speed[joint]):.0f} deg/s"
    if controller is None:
        text = (
            f"infeasible: joint {joint + 1} moves at {speed}, {beyond}; slow the path down (a lower"
            " speed or a longer duration)"
        )
    else:
        text = (
            f"infeasible: controller {controller!r} in the loop drove joint {joint + 1} to {speed},"
            f" {beyond}; check the controller (or slow the path down)"
        )
    return k, text, joint + 1, float(ratio[k, joint])


def saturated_joints(peak_ratio: Array) -> NDArray[np.int_]:
    """The joints (numbered 1-6) whose peak |torque| / limit (6,) reached the limit."""
    out: NDArray[np.int_] = np.flatnonzero(np.asarray(peak_ratio) >= SATURATION_RATIO) + 1
    return out
