"""A run from its config to its log: `prepare` (the path as the planner samples it, the robot with its
tool, the load), `plan_run` (sampled at the control rate, planned, screened for collisions) and `run`
(simulated), as `kr5sim plan` and `kr5sim run` do it.

The paper's constant speed starts and stops with a velocity step no arm can follow, so the built-in
paths by name (`line`, `circle`) carry a trapezoidal profile at `BUILTIN_ACCEL` unless told otherwise
(accel 0: the paper's constant speed), in `kr5sim plan`, `kr5sim run` and `load_path` alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from kr5sim.errors import InputError
from kr5sim.experiment.config import NONE, TASK, RunConfig
from kr5sim.kinematics import KR5
from kr5sim.planning import (
    PTP,
    TORQUE_SHARE,
    CartesianPath,
    Plan,
    feasible,
    lasting,
    load_path,
    moves_within_drives,
    plan,
    retime,
    sample,
    torque_ratio,
)
from kr5sim.sim import (
    InverseDynamics,
    Payload,
    SimLog,
    SimOptions,
    believed_at,
    check_plan,
    inverse_dynamics,
    make_payload,
    simulate,
)

T = TypeVar("T")


@dataclass(frozen=True)
class Setup:
    """What a config becomes before it is sampled: the timed path, the robot (with its tool) that
    follows it, the load on the flange (None: none), what the controller believes of it and the
    inverse dynamics its PTP moves and feasible timing were fitted to the drives with (None: none
    were).

    Attributes:
        config: the run's config.
        path: the timed path the planner samples.
        robot: the `KR5` (with its tool) that follows it.
        payload: the load on the flange (None: none).
        believed: what the controller believes of it (a `Payload`, "known", "none" or None).
        dynamics: the inverse dynamics the PTP moves and feasible timing were fitted to the drives with
            (None: none were).
    """

    config: RunConfig
    path: CartesianPath
    robot: KR5
    payload: Payload | None
    believed: Payload | str | None
    dynamics: InverseDynamics | None = None


def _in_file(task: str, key: str, make: Callable[[], T]) -> T:
    """`make()`, its InputError said of the task file's key (not of an argument the user did not give)."""
    try:
        return make()
    except InputError as exc:
        raise InputError(f"task {task!r}, {key}: {exc.message}") from None


def _load(config: RunConfig, base: CartesianPath) -> tuple[Payload | None, Payload | str | None]:
    """The real load (the config's, else the task file's) and the believed one."""
    payload: Payload | None
    if config.payload == TASK:
        load = base.payload
        payload = (
            None
            if load is None
            else _in_file(base.name, "payload", lambda: make_payload(**load, name=base.name))
        )
    else:
        payload = None if config.payload == NONE else config.payload
    believed = config.believed_payload
    if isinstance(believed, float):
        believed = believed_at(believed, payload)
    return payload, believed


def prepare(config: RunConfig) -> Setup:
    """The config's path as the planner samples it, and the robot that follows it: the task (its PTP
    moves resolved with this robot, the config's criterion and q_start, at its override, then each
    slowed to stay within the drives for this tool and load: `ptp.within_drives`), its speed,
    duration or acceleration and timing (`feasible`: within the joints' and the drives' limits); the
    tool (the config's, else the task file's) and the load.

    Args:
        config: the run's config

    Raises:
        InputError: a task file, tool or load that cannot be used.
        UnreachableError: a PTP move's pose has no IK branch.
    """
    given = None if config.tool is None else KR5(tool=config.tool)
    path = config.path
    if isinstance(path, CartesianPath):
        base = path
    else:  # PTP moves are read from the robot's joints: the tool given, else the task's
        base = load_path(
            path, robot=given, criterion=config.criterion, q_start=config.q_start, override=config.override
        )
    if given is not None:
        robot = given
    elif base.tool is not None:
        tool = base.tool
        robot = _in_file(base.name, "tool", lambda: KR5(tool=tool))
    else:
        robot = KR5()
    payload, believed = _load(config, base)
    dynamics = None
    if config.timing == "feasible" or base.timed.any():
        dynamics = _dynamics(config, robot, payload, believed)
        base = moves_within_drives(base, dynamics, dynamics.force_limit) if base.timed.any() else base
    if config.duration is not None:
        cartesian = lasting(retime(base, None, config.accel), config.duration)
    else:
        cartesian = retime(base, config.speed, config.accel)
    if config.timing == "feasible":
        start = start_configuration(config, cartesian)
        cartesian = feasible(cartesian, robot, start, config.criterion, dynamics=dynamics)
    return Setup(config, cartesian, robot, payload, believed, dynamics)


def _dynamics(
    config: RunConfig, robot: KR5, payload: Payload | None, believed: Payload | str | None
) -> InverseDynamics:
    """The run's inverse dynamics (`inverse_dynamics`): its tool, load, belief, plant, rate and servo."""
    return inverse_dynamics(
        robot.tool, payload, believed, config.plant, config.rate, config.interp, config.servo
    )


def torque_summary(setup: Setup) -> dict[str, Any]:
    """The plan's torque against the drives, from the run's inverse dynamics (`inverse_dynamics`):
    `torque_peak_ratio` (the largest joint's peak |torque| over its limit, sampled every 1 ms),
    `torque_peak_ratio_joints` (6,), `torque_share` (what the timing may ask) and `ptp_moves`, per
    PTP move its segment, `speed_scale`, `accel_scale`, `jerk_scale` (1: as planned) and duration [s]."""
    dynamics = setup.dynamics
    if dynamics is None:
        dynamics = _dynamics(setup.config, setup.robot, setup.payload, setup.believed)
    path = setup.path
    ratio = torque_ratio(
        path,
        setup.robot,
        dynamics,
        q_start=start_configuration(setup.config, path),
        criterion=setup.config.criterion,
    )
    moves = [
        {
            "segment": k,
            "speed_scale": seg.trajectory.drive_scale,
            "accel_scale": seg.trajectory.drive_scale**2,
            "jerk_scale": seg.trajectory.drive_scale**3,
            "duration_s": seg.duration,
        }
        for k, seg in enumerate(path.segments)
        if isinstance(seg, PTP)
    ]
    return {
        "torque_peak_ratio": float(ratio.max()),
        "torque_peak_ratio_joints": ratio.tolist(),
        "torque_share": TORQUE_SHARE,
        "ptp_moves": moves,
    }


def start_configuration(config: RunConfig, path: CartesianPath) -> tuple[float, ...] | None:
    """The configuration [rad] a plan starts from: the task's (its start pose's KUKA status and turn,
    found from the config's q_start), else the config's q_start (None: the planners' default)."""
    return config.q_start if path.q_start is None else tuple(path.q_start.tolist())


def plan_run(setup: Setup, steps: int | None = None, rate: float | None = None) -> Plan:
    """The setup's path sampled (at the config's control rate, or in `steps` equal steps, or at `rate`
    [Hz]) and planned, its collision screen checked (a CollisionError unless `allow_collision`).

    Args:
        setup: `prepare`'s result
        steps: sample in this many equal steps of distance instead
        rate: sample at this rate instead of the config's [Hz]

    Raises:
        CollisionError: a sample closer than `clearance_mm` (unless `allow_collision`).
        PlanningError: the planner cannot follow the path.
        UnreachableError: a sample has no IK branch.
    """
    config = setup.config
    samples = sample(
        setup.path, steps=steps, rate=rate if steps is not None or rate is not None else config.rate
    )
    planned = plan(
        setup.robot,
        samples,
        config.planner,
        config.criterion,
        start_configuration(config, setup.path),
        max_error_mm=config.max_error_mm,
    )
    check_plan(planned, config.clearance_mm, config.allow_collision)
    return planned


def sim_options(
    setup: Setup,
    log_path: Any = None,
    progress: Callable[[float], None] | None = None,
    log_kuka: bool = False,
) -> SimOptions:
    """`simulate`'s options for the setup, writing the log to `log_path` (None: no files).

    Args:
        setup: `prepare`'s result
        log_path: the log files' base name (PATH.csv, .npz, .json); None: no files
        progress: called with the fraction done (0 to 1)
        log_kuka: add KUKA's columns to the log files
    """
    c = setup.config
    return SimOptions(
        servo=c.servo,
        interp=c.interp,
        decimation=c.decimation,
        settle=c.settle,
        max_error_mm=np.inf if c.max_error_mm is None else c.max_error_mm,
        speed_tolerance=c.speed_tolerance,
        log_path=log_path,
        progress=progress,
        log_budget_mb=c.log_budget_mb,
        payload=setup.payload,
        believed_payload=setup.believed,
        log_kuka=log_kuka,
        controller=c.controller,
        controller_options=c.controller_options,
        plant=c.plant,
        tick_budget_s=c.tick_budget_s,
        allow_collision=c.allow_collision,
        config=c.summary(),
    )


def run(
    config: RunConfig | str | CartesianPath | None = None,
    /,
    *,
    log_path: Any = None,
    progress: Callable[[float], None] | None = None,
    log_kuka: bool = False,
    **fields: Any,
) -> SimLog:
    """Plan a run and simulate it: `run(RunConfig(path="line", rate=50))` and `run(path="line", rate=50)`
    are the same call (a path as the first argument: `run("task.toml", rate=50)`); with nothing given,
    `kr5sim run` with no options (the paper's line, analytic `first3`, 25 Hz, 0.25 m/s with a 1 m/s^2
    ramp, linear interpolation, the default servo). `fields` are `RunConfig`'s (on top of `config`).

    Outputs: `log_path` writes `<log_path>.csv`, `.npz` and `.json` as the run goes (with `log_kuka`,
    KUKA's columns too); `progress` is told the fraction done. The summary's `config` block is the
    config's own (`RunConfig.summary()`).

    Args:
        config: a `RunConfig`, a path (its name, a task file or a `CartesianPath`), or None
        log_path: the log files' base name (PATH.csv, .npz, .json); None: no files
        progress: called with the fraction done (0 to 1)
        log_kuka: add KUKA's columns to the log files (axis values [deg], X, Y, Z, A, B, C [mm, deg])
        **fields: `RunConfig` fields, on top of `config`

    Returns:
        The run's `SimLog`.

    Raises:
        InputError: an option that is not valid (naming it).
        PlanningError: the plan fails (`CollisionError`: it collides).
        UnreachableError: the path leaves the workspace.
        SimulationError: the simulation stopped early, with the log until then.
    """
    if isinstance(config, RunConfig):
        config = config.replace(**fields) if fields else config
    else:
        if config is not None:
            if "path" in fields:
                raise InputError("give the path once: as the first argument or as path=", arg="path")
            fields["path"] = config
        known = RunConfig.__dataclass_fields__
        unknown = sorted(set(fields) - set(known))
        if unknown:
            raise InputError(f"run takes no option {unknown[0]!r} (a RunConfig's: {', '.join(known)})")
        config = RunConfig(**fields)
    setup = prepare(config)
    planned = plan_run(setup)
    return simulate(planned, sim_options(setup, log_path, progress, log_kuka))


__all__ = ["Setup", "plan_run", "prepare", "run", "sim_options", "torque_summary"]
