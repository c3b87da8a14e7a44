"""`RunConfig`: every option of a run, once, with its type, default, unit, check, command-line flag and
help text. The command line's flags of `run`, `view`, `plan` and `compare`, a sweep's axes, compare's
`KEY=VALUE` keys, a sweep's input columns and a run summary's `config` block are all derived from it:
adding an option is adding one field here.

What the polymorphic fields accept (checked when the config is built, before anything is planned):

- `tool`: None (the task file's tool, else b6 = 0), a number (the b6 shorthand [m]), a name from
  models/tools.toml, a TOML file with a [tool] table, a (4, 4) flange-to-TCP transform [m] or a `Tool`;
  kept as a `Tool` (or None).
- `payload`: "task" (the default: the task file's load, if it has one), "none" or None (no load), a
  mass [kg] (at `payload_com_mm`, with `payload_inertia_kg_m2`) or a `Payload`; kept as a `Payload`,
  "none" or "task".
- `believed_payload`: "known" (the default: the controller's model carries the real load), "none" or
  None (it carries none), a mass [kg] (put at the real load's centre of mass) or a `Payload`.
- `plant`: "ideal", "realistic", a TOML file or a `PlantOptions`.
- `controller`: "precomputed" (the planner's targets, open loop), a name in `CONTROLLERS`,
  `MODULE:ATTR`, `path/to/file.py:ATTR` or a callable / `Controller` object.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kr5sim.checks import real, text
from kr5sim.errors import InputError
from kr5sim.geometry import kuka_axes_to_theta, theta_to_kuka_axes
from kr5sim.kinematics import CRITERIA, KR5, Tool, get_tool, read_model_facts, tool_names
from kr5sim.planning import MAX_ERROR_MM, PLANNERS, CartesianPath
from kr5sim.sim import (
    CONTROLLERS,
    INTERPOLATIONS,
    KNOWN,
    LOG_BUDGET_MB,
    PRESETS,
    RATED_KG,
    SERVOS,
    SETTLE_S,
    SPEED_TOLERANCE,
    TICK_BUDGET_S,
    Payload,
    PlantOptions,
    check_interp,
    check_servo,
    load_plant,
    make_payload,
)

TIMINGS = ("profile", "feasible")  # the path's own speed profile, or re-timed within the joints' limits
"""`timing`: the path's own speed profile, or re-timed within the joints' (and drives') limits."""
TASK = "task"  # payload: the task file's load, if it has one
"""`payload`: the task file's load, if it has one (the default)."""
NONE = "none"  # payload, believed_payload: no load
"""`payload`, `believed_payload`: no load."""
COMMANDS = ("run", "view", "compare", "plan")  # the commands whose flags come from `RunConfig`
"""The commands whose flags come from `RunConfig`: run, view, compare, plan."""


@dataclass(frozen=True)
class Option:
    """A field's command-line side and its documentation.

    Attributes:
        help: the flag's help text (and the field's documentation).
        unit: the value's unit ("" if none), as in "[m/s]".
        flag: the command-line flag (None: the Python API only).
        commands: the commands that have the flag.
        axis: a sweep axis, a compare key and an input column of a sweep's results.
        compare: a compare key too (without being a sweep axis).
        metavar: argparse's metavar.
        nargs: argparse's nargs.
        choices: argparse's choices.
        companion: (flag, help) of a switch in the flag's group that the `cli` conversion reads
            (--allow-error beside --max-error).
        number: the command line's (and compare's) text is a number.
        switch: a flag without a value that sets True.
        group: flags of one group are mutually exclusive.
        cli: the flag's value -> the field's (the parsed arguments beside it), e.g. degrees -> radians.
        defaults: a command's own default, where it differs.
    """

    help: str
    unit: str = ""
    flag: str | None = None
    commands: tuple[str, ...] = ("run", "view", "compare")
    axis: bool = False
    compare: bool = False
    metavar: str | tuple[str, ...] | None = None
    companion: tuple[str, str] | None = None
    nargs: int | None = None
    choices: tuple[str, ...] | None = None
    number: bool = False
    switch: bool = False
    group: str | None = None
    cli: Callable[[argparse.Namespace, Any], Any] | None = None
    defaults: Mapping[str, Any] = field(default_factory=dict)


def option(default: Any, check: Callable[[Any], Any] | None = None, **meta: Any) -> Any:
    """A `RunConfig` field: its default, its `check` (value -> the value kept, or InputError) and its
    `Option` (`meta`)."""
    return field(default=default, metadata={"option": Option(**meta), "check": check})


# checks: each takes what a user gives and returns what the config keeps, or raises InputError


def _finite(value: Any, name: str, low: float | None = None, strict: bool = True) -> float:
    number = real(value, name)
    if low is not None and (number <= low if strict else number < low):
        raise InputError(f"must be {'>' if strict else '>='} {low:g}, got {number:g}", arg=name)
    return number


def _speed(value: Any) -> float:
    speed = real(value, "speed")
    if speed <= 0:
        raise InputError(f"the Cartesian speed must be > 0 m/s, got {speed:g}", arg="speed", value=value)
    return speed


def _optional(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    return lambda value: None if value is None else check(value)


def _choice(name: str, choices: tuple[str, ...]) -> Callable[[Any], str]:
    return lambda value: text(value, name, choices)


def _path(value: Any) -> Any:
    if isinstance(value, CartesianPath):
        return value
    if not isinstance(value, str) or not value:
        raise InputError(
            f"must be 'line', 'circle', a task file or a CartesianPath, got {value!r}", arg="path"
        )
    return value


def _controller(value: Any) -> Any:
    if value is None or (isinstance(value, str) and (value in CONTROLLERS or ":" in value)):
        return value
    if isinstance(value, str):
        raise InputError(
            f"unknown controller {value!r}; choose one of {', '.join(CONTROLLERS)}, or MODULE:ATTR"
            " (a module importable from the working directory, or path/to/file.py:ATTR)",
            arg="controller",
        )
    if not callable(value) and not hasattr(value, "step"):
        raise InputError(
            f"must be a name, MODULE:ATTR or a controller, got {type(value).__name__}", arg="controller"
        )
    return value


def _tool(value: Any) -> Tool | None:
    if value is None or isinstance(value, Tool):
        return value
    if isinstance(value, int | float) and not isinstance(value, bool):
        return get_tool(None, real(value, "tool_offset"))
    return get_tool(value)


def _payload(value: Any) -> Any:
    if value is None or (isinstance(value, str) and value.lower() == NONE):
        return NONE
    if value == TASK or isinstance(value, Payload):
        return value
    if isinstance(value, int | float) and not isinstance(value, bool) and 0 < value <= RATED_KG:
        return float(value)  # made a Payload with its centre of mass below
    raise InputError(
        f'must be a mass [kg] in (0, {RATED_KG:g}], "none", "task" or a Payload, got {value!r}', arg="payload"
    )


def _believed(value: Any) -> Any:
    if value is None or (isinstance(value, str) and value.lower() == NONE):
        return None
    if value == KNOWN or isinstance(value, Payload):
        return value
    try:
        return real(float(value), "believed_payload", positive=True)
    except (TypeError, ValueError):
        raise InputError(
            "must be 'known', 'none' or a mass [kg]", arg="believed_payload", value=value
        ) from None


def _plant(value: Any) -> Any:
    load_plant(value)  # an InputError naming what is wrong
    return value


def _triple(name: str) -> Callable[[Any], tuple[float, float, float] | None]:
    def check(value: Any) -> tuple[float, float, float] | None:
        if value is None:
            return None
        numbers = np.asarray(value, dtype=float).ravel() if not isinstance(value, str) else np.array([])
        if numbers.size != 3 or not np.isfinite(numbers).all():
            raise InputError(f"must be three finite numbers, got {value!r}", arg=name)
        return (float(numbers[0]), float(numbers[1]), float(numbers[2]))

    return check


def _q_start(value: Any) -> tuple[float, ...] | None:
    if value is None:
        return None
    q = np.asarray(value, dtype=float).ravel()
    if q.size != 6 or not np.isfinite(q).all():
        raise InputError(f"must be six finite joint angles [rad], got {value!r}", arg="q_start")
    return tuple(float(v) for v in q)


def _pairs(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if isinstance(value, Mapping):
        return dict(value)
    pairs = list(value)
    keys = [key for key, _ in pairs]
    repeated = sorted({key for key in keys if keys.count(key) > 1})
    if repeated:
        raise InputError(f"option {repeated[0]!r} is given twice: give each once", arg="controller_options")
    return dict(pairs)


# the command line's conversions


def option_pair(text: str) -> tuple[str, Any]:
    """KEY=VALUE, the value a Python literal (number, True/False, quoted string, list) or else text.

    Args:
        text: the KEY=VALUE text

    Raises:
        argparse.ArgumentTypeError: no "=", or a KEY that is not a Python name.
    """
    key, sep, value = text.partition("=")
    if not sep or not key.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE with KEY a Python name, got {text!r}")
    try:
        parsed = ast.literal_eval(value.strip())
    except (ValueError, SyntaxError):
        parsed = value.strip()
    return key.strip(), parsed


def _degrees(args: argparse.Namespace, value: Any) -> Any:
    """--q-start: theta1..6 [deg], or A1..A6 [deg] with --kuka -> [rad] (A's ranges checked)."""
    if value is None:
        return None
    if not getattr(args, "kuka", False):
        return np.radians(np.asarray(value, dtype=np.float64))
    axes = np.asarray(value, dtype=np.float64)
    ends = theta_to_kuka_axes(KR5().joint_limits.T)  # (2, 6): A at each end of theta's range [deg]
    lo, hi = ends.min(axis=0), ends.max(axis=0)
    outside = np.flatnonzero((axes < lo - 1e-9) | (axes > hi + 1e-9))
    if outside.size:
        j = int(outside[0])
        raise InputError(
            f"A{j + 1} is at {axes[j]:.2f} deg, outside its range {lo[j]:.0f} .. {hi[j]:.0f} deg",
            arg="q_start",
        )
    return kuka_axes_to_theta(axes)


def _tool_text(args: argparse.Namespace, value: Any) -> Any:
    """--tool: a number is the b6 shorthand [m]; anything else a name or a TOML file."""
    if value is None:
        return None
    try:
        return float(value)
    except ValueError:
        return value


def _no_speed_check(args: argparse.Namespace, value: Any) -> Any:
    return None if value else SPEED_TOLERANCE


def _max_error(args: argparse.Namespace, value: Any) -> Any:
    return None if getattr(args, "allow_error", False) else value


def _believed_text(args: argparse.Namespace, value: Any) -> Any:
    try:
        return float(value)
    except (TypeError, ValueError):
        return value


@dataclass(frozen=True)
class RunConfig:
    """Every option of a run (`kr5sim.run`, `kr5sim run`): one frozen value, checked when it is made.

    `RunConfig(path="line", rate=50)` is `kr5sim run --rate 50`. Each field's unit, flag and help text
    are in its metadata (`options()`); the API reference's overview (and
    `kr5sim.experiment.config`'s docstring) says what the polymorphic fields accept.

    Attributes:
        path: the path: the paper's line or circle (a 1 m/s^2 trapezoidal profile) or a TOML task file
            (default line) (`--path`).
        planner: the planner: analytic, jacobian, pinv or clik (default analytic) (`--planner`).
        controller: who sets the joint targets at each tick: precomputed, analytic, jacobian, resolved-rate,
            clik, mink (default precomputed: the --planner's targets, open loop), or MODULE:ATTR (a class or
            function; MODULE importable from the working directory, or path/to/file.py) (`--controller`).
        criterion: branch selection for analytic (all, first3, weighted, manipulability, linf); the Jacobian
            planners' start branch (default first3; plan: all) (`--criterion`).
        rate: control rate [Hz] (default 25) (`--rate`).
        speed: Cartesian speed [m/s] (default: the task's; line and circle: 0.25) (`--speed`).
        duration: travel time [s] instead of --speed (default None: from the speed) (`--duration`).
        accel: trapezoidal profile [m/s^2]; 0: the paper's constant speed (default: 1 for line and circle,
            else the task's) (`--accel`).
        timing: profile (default): the speed and acceleration asked for; feasible: re-timed time-optimally
            so that no joint exceeds its speed and acceleration limits (the geometry kept) (`--timing`).
        override: the task's PTP moves at this share of the axes' speed [%] (a pendant's override; the
            acceleration scales with its square, the jerk with its cube; default: the task's, else 100)
            (`--override`).
        interp: the joint targets between ticks: hold or linear (default linear) (`--interp`).
        servo: the servo mode: pd, pd-ff, pd-ff-g, pd-id or cascade (default: the --plant's, else pd-id)
            (`--servo`).
        tool: the tool: a number is b6, the TCP's offset beyond the wrist centre along axis 6 [m] (0.115 is
            the flange point); a name from models/tools.toml (point-c, flange, torch); or a TOML file with a
            [tool] table. Default: a task file's `tool`, else b6 = 0, the paper's point C (`--tool`).
        payload: a load on the flange: a mass [kg], at most 5 (at `payload_com_mm`), a `Payload`, "none",
            or "task" (default: the task file's load, if any) (`--payload`).
        payload_com_mm: its centre of mass in KUKA's flange frame, Z out of the flange (LOAD_DATA's CM) [mm]
            (default 0 0 0) (`--payload-com`).
        payload_inertia_kg_m2: its principal moments about the centre of mass, flange axes [kg m^2]
            (default: a 50 mm sphere) (`--payload-inertia`).
        believed_payload: what the controller's model carries: the payload (known, the default), none, or KG
            at the same centre of mass (`--believed-payload`).
        plant: how the simulated arm differs from the controller's model: ideal (default), realistic
            (friction, encoder, delays, mass error, cascade servo; see docs/guide/plants.md) or a TOML file
            (`--plant`).
        controller_options: the controller's keyword options, e.g. {"gain": 17} (resolved-rate's rate
            [1/s]) (default None: none) (`--controller-option KEY=VALUE`, repeatable).
        tick_budget_s: wall time a user's controller may take for one tick [s] (default 1; built-in
            controllers have none) (`--tick-budget`).
        q_start: the configuration the arm starts from, theta1..6 [rad] (`--q-start` takes degrees, or
            A1..A6 with --kuka): the first sample's branch is the one nearest it (default: nearest home;
            eq. 9 for criterion manipulability).
        max_error_mm: fail where the plan's own error (and, for run, the simulated error) exceeds this [mm]
            (default 100; compare: never) (`--max-error`).
        clearance_mm: the margin the arm must keep from the floor, the task's obstacles and itself [mm]
            (default 0) (`--clearance`).
        allow_collision: report a colliding plan (and, for run, the simulated contacts) and go on, instead
            of exit 2 (default False) (`--allow-collision`).
        settle: simulated after the end [s] (default 0.5) (`--settle`).
        speed_tolerance: stop where a joint exceeds this times its maximum speed [-] (default 1.1; None:
            never, `--no-speed-check`).
        decimation: log every N-th physics step (default 1: every step) (`--decimation`).
        log_budget_mb: the most a run's kept log may take in its temporary file [MB] (default 16384)
            (Python API only).
    """

    path: Any = option(
        "line",
        _path,
        flag="--path",
        metavar="line|circle|FILE",
        commands=COMMANDS,
        help="the path: the paper's line or circle (a 1 m/s^2 trapezoidal profile) or a TOML task file",
    )
    planner: str = option(
        "analytic",
        _choice("planner", PLANNERS),
        flag="--planner",
        choices=PLANNERS,
        axis=True,
        commands=("run", "view", "plan"),
        help="the planner (default analytic)",
    )
    controller: Any = option(
        "precomputed",
        _controller,
        flag="--controller",
        metavar="NAME|MODULE:ATTR",
        axis=True,
        commands=("run", "view"),
        help=f"who sets the joint targets at each tick: {', '.join(CONTROLLERS)} (default precomputed: the"
        " --planner's targets, open loop), or MODULE:ATTR (a class or function; MODULE importable from the"
        " working directory, or path/to/file.py)",
    )
    criterion: str = option(
        "first3",
        _choice("criterion", CRITERIA),
        flag="--criterion",
        choices=CRITERIA,
        axis=True,
        commands=("run", "view", "plan"),
        defaults={"plan": "all"},
        help="branch selection for analytic; the Jacobian planners' start branch (default first3; plan: all)",
    )
    rate: float = option(
        25.0,
        lambda v: _finite(v, "rate", 0.0),
        flag="--rate",
        unit="Hz",
        metavar="HZ",
        number=True,
        axis=True,
        commands=("run", "view"),
        help="control rate [Hz] (default 25)",
    )
    speed: float | None = option(
        None,
        _optional(_speed),
        flag="--speed",
        unit="m/s",
        metavar="M_S",
        number=True,
        axis=True,
        group="pace",
        commands=COMMANDS,
        help="Cartesian speed [m/s] (default: the task's; line and circle: 0.25)",
    )
    duration: float | None = option(
        None,
        _optional(lambda v: _finite(v, "duration", 0.0)),
        flag="--duration",
        unit="s",
        metavar="S",
        number=True,
        group="pace",
        commands=COMMANDS,
        help="travel time [s] instead of --speed",
    )
    accel: float | None = option(
        None,
        _optional(lambda v: _finite(v, "accel", 0.0, strict=False)),
        flag="--accel",
        unit="m/s^2",
        metavar="M_S2",
        number=True,
        axis=True,
        commands=COMMANDS,
        help="trapezoidal profile [m/s^2]; 0: the paper's constant speed (default: 1 for line and circle,"
        " else the task's)",
    )
    timing: str = option(
        "profile",
        _choice("timing", TIMINGS),
        flag="--timing",
        choices=TIMINGS,
        commands=COMMANDS,
        help="profile (default): the speed and acceleration asked for; feasible: re-timed time-optimally"
        " so that no joint exceeds its speed and acceleration limits (the geometry kept)",
    )
    override: float | None = option(
        None,
        _optional(lambda v: _finite(v, "override", 0.0)),
        flag="--override",
        unit="%",
        metavar="PCT",
        number=True,
        commands=COMMANDS,
        help="the task's PTP moves at this share of the axes' speed [%%] (a pendant's override; the"
        " acceleration scales with its square, the jerk with its cube; default: the task's, else 100)",
    )
    interp: str = option(
        "linear",
        check_interp,
        flag="--interp",
        choices=INTERPOLATIONS,
        axis=True,
        commands=("run", "view"),
        help="between ticks (default linear)",
    )
    servo: str | None = option(
        None,
        _optional(check_servo),
        flag="--servo",
        choices=SERVOS,
        axis=True,
        commands=("run", "view"),
        help="the servo mode (default: the --plant's, else pd-id)",
    )
    tool: Tool | None = option(
        None,
        _tool,
        flag="--tool",
        metavar="B6|NAME|FILE",
        axis=True,
        cli=_tool_text,
        commands=COMMANDS,
        help="the tool: a number is b6, the TCP's offset beyond the wrist centre along axis 6 [m] (0.115"
        f" is the flange point); a name from models/tools.toml ({', '.join(tool_names())}); or a TOML"
        " file with a [tool] table. Default: a task file's `tool`, else b6 = 0, the paper's point C",
    )
    payload: Any = option(
        TASK,
        _payload,
        flag="--payload",
        unit="kg",
        metavar="KG",
        number=True,
        axis=True,
        defaults={command: TASK for command in COMMANDS},
        help=f"a load on the flange [kg], at most {RATED_KG:g} (default: the task file's, if any)",
    )
    payload_com_mm: tuple[float, float, float] | None = option(
        None,
        _triple("payload_com_mm"),
        flag="--payload-com",
        unit="mm",
        metavar=("X", "Y", "Z"),
        nargs=3,
        number=True,
        help="its centre of mass in KUKA's flange frame, Z out of the flange (LOAD_DATA's CM) [mm]"
        " (default 0 0 0)",
    )
    payload_inertia_kg_m2: tuple[float, float, float] | None = option(
        None,
        _triple("payload_inertia_kg_m2"),
        flag="--payload-inertia",
        unit="kg m^2",
        metavar=("JX", "JY", "JZ"),
        nargs=3,
        number=True,
        help="its principal moments about the centre of mass, flange axes [kg m^2] (default: a 50 mm sphere)",
    )
    believed_payload: Any = option(
        KNOWN,
        _believed,
        flag="--believed-payload",
        metavar="known|none|KG",
        compare=True,
        cli=_believed_text,
        help="what the controller's model carries: the payload (known, the default), none, or KG at the"
        " same centre of mass",
    )
    plant: Any = option(
        "ideal",
        _plant,
        flag="--plant",
        metavar="|".join(PRESETS) + "|FILE",
        axis=True,
        commands=("run", "view"),
        help="how the simulated arm differs from the controller's model: ideal (default), realistic"
        " (friction, encoder, delays, mass error, cascade servo; see docs/guide/plants.md) or a TOML file",
    )
    controller_options: Mapping[str, Any] = option(
        None,
        _pairs,
        flag="--controller-option",
        metavar="KEY=VALUE",
        commands=("run", "view"),
        help="a keyword option for the controller (repeatable), e.g. gain=17 (resolved-rate's rate [1/s])",
    )
    tick_budget_s: float = option(
        TICK_BUDGET_S,
        lambda v: _finite(v, "tick_budget_s", 0.0),
        flag="--tick-budget",
        unit="s",
        metavar="S",
        number=True,
        commands=("run", "view"),
        help=f"wall time a user's controller may take for one tick [s] (default {TICK_BUDGET_S:g};"
        " built-in controllers have none)",
    )
    q_start: tuple[float, ...] | None = option(
        None,
        _q_start,
        flag="--q-start",
        unit="rad",
        metavar="DEG",
        nargs=6,
        number=True,
        cli=_degrees,
        commands=COMMANDS,
        help="the configuration the arm starts from, theta1..6 [deg] (A1..A6 with --kuka): the first sample's"
        " branch is the one nearest it (default: nearest home; eq. 9 for --criterion manipulability)",
    )
    max_error_mm: float | None = option(
        MAX_ERROR_MM,
        _optional(lambda v: _finite(v, "max_error_mm", 0.0)),
        flag="--max-error",
        unit="mm",
        metavar="MM",
        number=True,
        group="error",
        cli=_max_error,
        companion=("--allow-error", "keep a plan however far its own error is off the path"),
        commands=COMMANDS,
        defaults={"compare": None},
        help=f"fail where the plan's own error (and, for run, the simulated error) exceeds this [mm]"
        f" (default {MAX_ERROR_MM:g}; compare: never)",
    )
    clearance_mm: float = option(
        0.0,
        lambda v: _finite(v, "clearance_mm", 0.0, strict=False),
        flag="--clearance",
        unit="mm",
        metavar="MM",
        number=True,
        commands=COMMANDS,
        help="the margin the arm must keep from the floor, the task's obstacles and itself [mm] (default 0)",
    )
    allow_collision: bool = option(
        False,
        bool,
        flag="--allow-collision",
        switch=True,
        commands=COMMANDS,
        help="report a colliding plan (and, for run, the simulated contacts) and go on, instead of exit 2",
    )
    settle: float = option(
        SETTLE_S,
        lambda v: _finite(v, "settle", 0.0, strict=False),
        flag="--settle",
        unit="s",
        metavar="S",
        number=True,
        help=f"simulated after the end [s] (default {SETTLE_S:g})",
    )
    speed_tolerance: float | None = option(
        SPEED_TOLERANCE,
        _optional(lambda v: _finite(v, "speed_tolerance", 0.0)),
        flag="--no-speed-check",
        switch=True,
        cli=_no_speed_check,
        commands=("run", "view"),
        help=f"do not stop when a joint exceeds {SPEED_TOLERANCE:g}x its maximum speed",
    )
    decimation: int = option(
        1,
        lambda v: int(_finite(v, "decimation", 1.0, strict=False)),
        flag="--decimation",
        metavar="N",
        number=True,
        commands=("run",),
        help="log every N-th physics step",
    )
    log_budget_mb: float = option(
        LOG_BUDGET_MB,
        lambda v: _finite(v, "log_budget_mb", 0.0),
        unit="MB",
        help="the most a run's kept log may take in its temporary file [MB]",
    )

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check = f.metadata["check"]
            if check is not None:
                object.__setattr__(self, f.name, check(getattr(self, f.name)))
        if self.speed is not None and self.duration is not None:
            raise InputError(
                f"give a speed ({self.speed!r} m/s) or a duration ({self.duration!r} s), not both: each sets"
                " the pace",
                arg="duration",
                value=self.duration,
            )
        if self.decimation != float(self.decimation) or self.decimation < 1:
            raise InputError("must be a whole number >= 1", arg="decimation", value=self.decimation)
        self._check_payload()
        self._check_rate()

    def _check_payload(self) -> None:
        """A mass becomes a `Payload` at its centre of mass; the centre and inertia need a mass."""
        extras = self.payload_com_mm is not None or self.payload_inertia_kg_m2 is not None
        if isinstance(self.payload, float):
            com = (0.0, 0.0, 0.0) if self.payload_com_mm is None else self.payload_com_mm
            made = make_payload(self.payload, com, self.payload_inertia_kg_m2, name=f"{self.payload:g} kg")
            object.__setattr__(self, "payload", made)
        elif extras:
            raise InputError(
                "payload_com_mm and payload_inertia_kg_m2 describe a payload mass: give its mass too",
                arg="payload_com_mm",
            )

    def _check_rate(self) -> None:
        """A control rate the physics cannot tick at is refused before anything is sampled."""
        physics_hz = 1.0 / _timestep()
        if self.rate > physics_hz:
            raise InputError(
                f"control rate {self.rate:g} Hz is above the {physics_hz:g} Hz physics rate", arg="rate"
            )

    def replace(self, **changes: Any) -> RunConfig:
        """A copy with `changes` (checked like a new config).

        A payload given as a mass with `payload_com_mm` or `payload_inertia_kg_m2` is built again from
        its mass, so those two fields can be changed alone.

        Args:
            **changes: fields and their new values
        """
        folded = self.payload_com_mm is not None or self.payload_inertia_kg_m2 is not None
        if folded and "payload" not in changes and isinstance(self.payload, Payload):
            changes["payload"] = self.payload.mass  # the mass it was made from, at the (new) centre
        return dataclasses.replace(self, **changes)

    def summary(self) -> dict[str, Any]:
        """JSON-ready: each field as a run was asked (a summary's `config` block)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


def _timestep() -> float:
    """The MJCF's physics timestep [s]."""
    return float(read_model_facts().timestep)


def _plain(value: Any) -> Any:
    """A field's value for JSON: names for tools, payloads and plants; lists for arrays."""
    if isinstance(value, Tool):
        return value.summary()
    if isinstance(value, Payload):
        return value.summary()
    if isinstance(value, CartesianPath):
        return value.name
    if isinstance(value, PlantOptions):
        return "PlantOptions"
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return getattr(value, "__name__", type(value).__name__)


def options(cls: type[RunConfig] = RunConfig) -> dict[str, tuple[dataclasses.Field[Any], Option]]:
    """Each field's name -> (the field, its `Option`), in the config's order.

    Args:
        cls: the config class
    """
    return {f.name: (f, f.metadata["option"]) for f in dataclasses.fields(cls) if "option" in f.metadata}


def axes(cls: type[RunConfig] = RunConfig) -> tuple[str, ...]:
    """The sweep's axes (and a sweep's input columns), in the config's order.

    Args:
        cls: the config class
    """
    return tuple(name for name, (_, meta) in options(cls).items() if meta.axis)


def compare_keys(cls: type[RunConfig] = RunConfig) -> tuple[str, ...]:
    """compare's `KEY=VALUE` keys: the sweep's axes, the fields marked `compare`, and `label`.

    Args:
        cls: the config class
    """
    return (*(name for name, (_, meta) in options(cls).items() if meta.axis or meta.compare), "label")


def flags(cls: type[RunConfig] = RunConfig) -> dict[str, str]:
    """Each field that has a flag -> its flag.

    Args:
        cls: the config class
    """
    return {name: meta.flag for name, (_, meta) in options(cls).items() if meta.flag is not None}


def check_value(name: str, value: Any, cls: type[RunConfig] = RunConfig) -> Any:
    """`value` checked as field `name`'s (InputError if it is not one): what the config would keep.

    Args:
        name: a field's name
        value: the value given
        cls: the config class
    """
    found = options(cls).get(name)
    if found is None:
        raise InputError(f"unknown option {name!r} (known: {', '.join(options(cls))})")
    check = found[0].metadata["check"]
    return value if check is None else check(value)
