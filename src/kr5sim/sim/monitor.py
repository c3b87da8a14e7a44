"""The run's monitor: when a simulation must stop, and why, in words with that step's numbers.

A run stops at the first physics step where the state is not finite, the end-effector is more than
`MAX_ERROR_MM` off the path (diverged), a joint runs faster than `SPEED_TOLERANCE` times the KR5's
maximum speed (infeasible), or MuJoCo raised a warning (it resets an unstable state). A run whose
drives saturate (a joint's torque reaching its limit) goes on, flagged in its summary. With a
controller in the loop (other than `precomputed`, the plan's targets) the message names it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

MAX_ERROR_MM = 100.0  # a run whose end-effector strays this far from the path has diverged
SPEED_TOLERANCE = 1.1  # a joint faster than this times the KR5's maximum speed is infeasible
# MuJoCo clamps each joint's actuator torque to its limit exactly: a peak this close to it saturated
SATURATION_RATIO = 1.0 - 1e-9
DEFAULT_CONTROLLER = "precomputed"  # the plan's targets followed by the servos: the path is to blame


def check(
    t: Array,
    qpos: Array,
    qvel: Array,
    err_mm: Array,
    mujoco_warnings: list[str],
    max_speed: Array,
    max_error_mm: float = MAX_ERROR_MM,
    speed_tolerance: float | None = SPEED_TOLERANCE,
    controller: str | None = None,
) -> tuple[int, str] | None:
    """The first bad step of a chunk (row into its arrays) and the reason; None if all is well.

    Args:
        t: (n,) times [s]; qpos, qvel: (n, 6) [rad, rad/s]; err_mm: (n,) end-effector position error.
        mujoco_warnings: MuJoCo's warnings so far (as `Plant.warnings`); blamed on the chunk's last step,
            as exact as is known.
        max_speed: (6,) the KR5's joint speeds [rad/s].
        controller: the controller in the loop (None or `DEFAULT_CONTROLLER`: the plan's targets),
            named in the message as what to check first.
    """
    ours = controller not in (None, DEFAULT_CONTROLLER)
    check_it = "; check the controller (or slow the path down)" if ours else ""
    blame = f" with controller {controller!r} in the loop{check_it}" if ours else ""
    found: list[tuple[int, str]] = []
    finite = np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1)
    if not finite.all():
        k = int(np.argmin(finite))
        found.append((k, f"diverged: the simulation state is not finite at t = {t[k]:.3f} s{blame}"))
    if mujoco_warnings:
        k = len(t) - 1
        warned = ", ".join(mujoco_warnings)
        found.append((k, f"diverged: MuJoCo warnings by t = {t[k]:.3f} s: {warned}{blame}"))
    off = err_mm > max_error_mm
    if off.any():
        k = int(np.argmax(off))
        what = (
            f"controller {controller!r} in the loop drove the end-effector" if ours else "the end-effector is"
        )
        found.append(
            (
                k,
                f"diverged: {what} {err_mm[k]:.1f} mm off the path at t = {t[k]:.3f} s"
                f" (limit {max_error_mm:g} mm){check_it}",
            )
        )
    if speed_tolerance is not None:
        found += _too_fast(t, qvel, max_speed, speed_tolerance, controller if ours else None)
    return min(found) if found else None


def _too_fast(
    t: Array, qvel: Array, max_speed: Array, tolerance: float, controller: str | None = None
) -> list[tuple[int, str]]:
    """The first step where a joint exceeds `tolerance` times its maximum speed, naming the fastest
    (and the controller in the loop, if one is named)."""
    ratio = np.abs(qvel) / max_speed
    over = (ratio > tolerance).any(axis=1)
    if not over.any():
        return []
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
    return [(k, text)]


def saturated_joints(peak_ratio: Array) -> NDArray[np.int_]:
    """The joints (numbered 1-6) whose peak |torque| / limit (6,) reached the limit."""
    out: NDArray[np.int_] = np.flatnonzero(np.asarray(peak_ratio) >= SATURATION_RATIO) + 1
    return out
