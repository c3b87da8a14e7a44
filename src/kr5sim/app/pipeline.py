"""`run`: from a path's name or file to a simulated log in one call, as `kr5sim run` does it.

The paper's constant speed starts and stops with a velocity step no arm can follow, so `run` times
the paper's built-in paths with a trapezoidal profile at `DEFAULT_ACCEL` unless told otherwise
(accel 0: the paper's constant speed).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kr5sim.errors import InputError
from kr5sim.kinematics import KR5
from kr5sim.planning import BUILTIN, MAX_ERROR_MM, CartesianPath, lasting, load_path, plan, retime, sample
from kr5sim.sim import DEFAULT_SERVO, SimLog, make_payload, simulate

SIMULATE_OPTIONS = {
    "decimation",
    "settle",
    "speed_tolerance",
    "log_path",
    "progress",
    "log_budget_mb",
    "payload",
    "believed_payload",
    "log_kuka",
}
DEFAULT_ACCEL = 1.0  # [m/s^2] the built-in paths' profile in `run` (a LIN move's ramp); 0: constant speed


def run(
    path: str | CartesianPath = "line",
    planner: str = "analytic",
    criterion: str = "first3",
    rate: float = 25.0,
    speed: float | None = None,
    duration: float | None = None,
    accel: float | None = None,
    interp: str = "linear",
    servo: str = DEFAULT_SERVO,
    tool_offset: float = 0.0,
    q_start: ArrayLike | None = None,
    max_error_mm: float | None = MAX_ERROR_MM,
    tool: Any = None,
    **options: Any,
) -> SimLog:
    """Plan `path` at `rate` [Hz] and simulate it: the defaults are `kr5sim run` with no options (the
    paper's line, analytic `first3`, 25 Hz, its 0.25 m/s, linear interpolation, the default servo).

    Args:
        path: `line`, `circle`, a TOML task file or a `CartesianPath`.
        speed: [m/s] replaces the task's speeds; `duration` [s] instead sets the speed that takes that
            long (for a constant profile exactly; a trapezoid adds speed / accel).
        accel: [m/s^2] trapezoidal profile; 0 is the constant speed; None keeps a task file's or
            `CartesianPath`'s profile and gives the built-in paths `DEFAULT_ACCEL`.
        tool_offset: b6 [m] for the planner's kinematics and the simulated `ee` site alike.
        tool: a tool instead (a library name, a TOML file, a `Tool` or a flange-to-TCP (4, 4); see
            `KR5`): the planner's TCP and the simulated `ee` site.
        q_start: the configuration the arm starts from [rad] (see `kr5sim.plan`).
        max_error_mm: [mm] how far off the path is too far, for the plan's own error and for the
            simulated end-effector alike; None: never stop for it.
        options: go to `simulate` (decimation, settle, speed_tolerance, log_path, progress, log_budget_mb,
            payload, believed_payload).
    """
    unknown = sorted(set(options) - SIMULATE_OPTIONS)
    if unknown:
        raise InputError(
            f"run takes no option {unknown[0]!r} (simulate's: {', '.join(sorted(SIMULATE_OPTIONS))})"
        )
    base = path if isinstance(path, CartesianPath) else load_path(path)
    if accel is None and isinstance(path, str) and path in BUILTIN:
        accel = DEFAULT_ACCEL
    if duration is not None:
        cartesian = lasting(retime(base, None, accel), duration)
    else:
        cartesian = retime(base, speed, accel)
    samples = sample(cartesian, rate=rate)
    if tool is None and not tool_offset:
        tool = base.tool  # a task file's tool
    if "payload" not in options and base.payload is not None:  # and its load
        options["payload"] = make_payload(**base.payload, name=f"{base.name}'s payload")
    robot = KR5(tool_offset, tool=tool)
    planned = plan(robot, samples, planner, criterion, q_start, max_error_mm=max_error_mm)
    limit = np.inf if max_error_mm is None else max_error_mm
    return simulate(planned, servo, interp, max_error_mm=limit, **options)
