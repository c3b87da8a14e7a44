"""`run`: from a path's name or file to a simulated log in one call, as `kr5sim run` does it.

The paper's constant speed starts and stops with a velocity step no arm can follow, so `run` times
the paper's built-in paths with a trapezoidal profile at `DEFAULT_ACCEL` unless told otherwise
(accel 0: the paper's constant speed).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from kr5sim.checks import text
from kr5sim.errors import InputError
from kr5sim.kinematics import KR5
from kr5sim.planning import (
    BUILTIN,
    MAX_ERROR_MM,
    CartesianPath,
    feasible,
    lasting,
    load_path,
    plan,
    retime,
    sample,
)
from kr5sim.sim import Payload, SimLog, check_plan, make_payload, simulate

T = TypeVar("T")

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
    "controller",
    "controller_options",
    "plant",
    "tick_budget_s",
    "allow_collision",
}
TIMINGS = ("profile", "feasible")  # the path's own speed profile, or re-timed within the joints' limits
DEFAULT_ACCEL = 1.0  # [m/s^2] the built-in paths' profile in `run` (a LIN move's ramp); 0: constant speed


def _in_file(task: str, key: str, make: Callable[[], T]) -> T:
    """`make()`, its InputError said of the task file's key (not of an argument the user did not give)."""
    try:
        return make()
    except InputError as exc:
        raise InputError(f"task {task!r}, {key}: {exc.message}") from None


def believed_at(mass_kg: float, real: Payload | None) -> Payload:
    """A believed load of `mass_kg` at the real load's centre of mass (its inertia scaled by the mass)."""
    try:
        if real is None:
            return make_payload(mass_kg, name=f"{mass_kg:g} kg (believed)")
        scale = float(mass_kg) / real.mass
        return make_payload(
            mass_kg,
            [1e3 * c for c in real.com],
            [scale * j for j in real.inertia],
            name=f"{mass_kg:g} kg (believed)",
        )
    except InputError as exc:
        raise InputError(exc.message, arg="believed_payload", value=mass_kg) from None


def _robot_and_load(base: CartesianPath, given: KR5 | None, options: dict[str, Any]) -> KR5:
    """The robot with the tool asked for (`given`, else the task file's), and the task file's load put
    into `options` unless one is given; a believed mass goes to the load's centre of mass."""
    if given is not None:
        robot = given
    elif base.tool is not None:
        robot = _in_file(base.name, "tool", lambda: KR5(tool=base.tool))
    else:
        robot = KR5()
    load = base.payload
    if "payload" not in options and load is not None:
        options["payload"] = _in_file(base.name, "payload", lambda: make_payload(**load, name=base.name))
    believed = options.get("believed_payload")
    if isinstance(believed, int | float) and not isinstance(believed, bool):
        options["believed_payload"] = believed_at(believed, options.get("payload"))
    return robot


def prepare(
    path: str | CartesianPath,
    speed: float | None,
    duration: float | None,
    accel: float | None,
    tool: Any,
    tool_offset: float | None,
    q_start: ArrayLike | None,
    criterion: str,
    timing: str = "profile",
    override: float | None = None,
    options: dict[str, Any] | None = None,
    builtin_accel: float | None = DEFAULT_ACCEL,
) -> tuple[CartesianPath, KR5]:
    """The path as the planner samples it and the robot that follows it, as `run` and `kr5sim plan`
    make them: the task (its PTP moves resolved with this robot, `criterion` and `q_start`, at
    `override` [%]), its speed, duration or acceleration, and its `timing` (`TIMINGS`); the task's
    load goes into `options` (see `run`). The built-in paths get `builtin_accel` [m/s^2] unless
    `accel` is given (None: the paper's constant speed)."""
    text(timing, "timing", TIMINGS)
    if speed is not None and duration is not None:
        raise InputError(
            f"give a speed ({speed!r} m/s) or a duration ({duration!r} s), not both: each sets the pace",
            arg="duration",
            value=duration,
        )
    given = None if tool is None and tool_offset is None else KR5(tool_offset or 0.0, tool=tool)
    if isinstance(path, CartesianPath):
        base = path
    else:  # PTP moves are read from the robot's joints: the tool given, else the task's
        base = load_path(path, robot=given, criterion=criterion, q_start=q_start, override=override)
    if accel is None and isinstance(path, str) and path in BUILTIN:
        accel = builtin_accel
    robot = _robot_and_load(base, given, {} if options is None else options)
    if duration is not None:
        cartesian = lasting(retime(base, None, accel), duration)
    else:
        cartesian = retime(base, speed, accel)
    if timing == "feasible":
        if cartesian.timed.any():
            raise InputError(
                "re-times lines and circles: PTP moves are timed by their axes' limits already",
                arg="timing",
                value=timing,
            )
        cartesian = feasible(cartesian, robot, q_start, criterion)
    return cartesian, robot


def run(
    path: str | CartesianPath = "line",
    planner: str = "analytic",
    criterion: str = "first3",
    rate: float = 25.0,
    speed: float | None = None,
    duration: float | None = None,
    accel: float | None = None,
    interp: str = "linear",
    servo: str | None = None,
    tool_offset: float | None = None,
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
        tool_offset: b6 [m] for the planner's kinematics and the simulated `ee` site alike (None: the
            task file's tool, else 0).
        tool: a tool instead (a library name, a TOML file, a `Tool` or a flange-to-TCP (4, 4); see
            `KR5`): the planner's TCP and the simulated `ee` site.
        q_start: the configuration the arm starts from [rad] (see `kr5sim.plan`).
        max_error_mm: [mm] how far off the path is too far, for the plan's own error and for the
            simulated end-effector alike; None: never stop for it.
        servo: the servo mode (None: the plant's, else `DEFAULT_SERVO`).
        options: go to `simulate` (decimation, settle, speed_tolerance, log_path, progress, log_budget_mb,
            payload, believed_payload, log_kuka, controller, controller_options, plant, tick_budget_s),
            but `timing` ("profile" or "feasible") and `override` (a task's PTP override [%]), which go
            to `prepare`, and `clearance_mm`, the plan's collision margin [mm] (a CollisionError where
            it comes closer, unless `allow_collision`).
    """
    unknown = sorted(set(options) - SIMULATE_OPTIONS - {"timing", "override", "clearance_mm"})
    if unknown:
        raise InputError(
            f"run takes no option {unknown[0]!r} (simulate's: {', '.join(sorted(SIMULATE_OPTIONS))})"
        )
    timing, override = options.pop("timing", "profile"), options.pop("override", None)
    cartesian, robot = prepare(
        path, speed, duration, accel, tool, tool_offset, q_start, criterion, timing, override, options
    )
    samples = sample(cartesian, rate=rate)
    planned = plan(robot, samples, planner, criterion, q_start, max_error_mm=max_error_mm)
    check_plan(planned, options.pop("clearance_mm", 0.0), bool(options.get("allow_collision", False)))
    limit = np.inf if max_error_mm is None else max_error_mm
    return simulate(planned, servo, interp, max_error_mm=limit, **options)
