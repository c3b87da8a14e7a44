"""Running a plan in MuJoCo: the plant starts at rest at the plan's first configuration (qpos = ctrl,
qvel = 0), the control law (`kr5sim.sim.control`) turns the plan's targets into servo inputs at every
physics step, and MuJoCo's C rollout simulates them in chunks, with the monitor's checks between chunks.

The plan carries what the run must agree with: its samples' path and control rate, and the tool it
was planned for. The planners here use their own commanded angles (none reads the measured state),
so the whole command sequence is known before simulating.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mujoco import rollout
from numpy.typing import NDArray

from kr5sim.errors import InputError, Kr5simWarning, SimulationError
from kr5sim.geometry import matrix_to_quat, quat_angle
from kr5sim.planning import CartesianPath, Plan
from kr5sim.sim import monitor
from kr5sim.sim.control import check_interp, servo_inputs
from kr5sim.sim.log import RunSummary, SimLog, check_log_target, first_of_tick
from kr5sim.sim.plant import DEFAULT_SERVO, Plant

Array = NDArray[np.float64]

RATE_RANGE = (10.0, 50.0)  # [Hz] the paper's controller update rates; others run with a warning
SETTLE_S = 0.5  # [s] simulated after the last tick, holding the final target
CHUNK_S = 1.0  # [s] simulated per rollout call (checks and progress between chunks)

Progress = Callable[[float], None]  # told the fraction done, 0..1


@dataclass(frozen=True)
class Trace:
    """What a run recorded, per physics step (n of them): times, commands, states and sensors."""

    t: Array
    tick: NDArray[np.int_]
    q_cmd: Array
    ctrl: Array
    qpos: Array
    qvel: Array
    sensors: Array
    desired: Array  # (n, 4, 4) the path's poses


def simulate(
    planned: Plan,
    servo: str = DEFAULT_SERVO,
    interp: str = "linear",
    decimation: int = 1,
    settle: float = SETTLE_S,
    max_error_mm: float = monitor.MAX_ERROR_MM,
    speed_tolerance: float | None = monitor.SPEED_TOLERANCE,
    log_path: str | Path | None = None,
    progress: Progress | None = None,
) -> SimLog:
    """Simulate a plan made on `sample(path, rate=...)`; returns the log (and writes it if asked).

    Args:
        servo: one of `SERVOS`; interp: `hold` or `linear` between ticks.
        decimation: log every n-th physics step; settle: [s] simulated after the path's end.
        max_error_mm, speed_tolerance: the monitor's limits (see `kr5sim.sim.monitor`).
        log_path: write `<log_path>.csv`, `.npz` and `.json` (also when the run stops early).
        progress: called with the fraction simulated after each chunk.
    Raises:
        SimulationError: the state stopped being finite, the end-effector strayed more than
            `max_error_mm` from the path, a joint ran faster than `speed_tolerance` times its
            maximum speed (None: no check), or MuJoCo raised a warning. The log until then is on the
            exception and, with `log_path`, written.
    """
    tic = time.perf_counter()
    _check_args(interp, decimation, settle, max_error_mm, speed_tolerance)
    log_base = None if log_path is None else check_log_target(log_path)
    path, rate = _clock(planned)
    plant = Plant(planned.tool_offset, servo)
    dt = plant.timestep
    if rate > 1.0 / dt:
        raise InputError(f"control rate {rate:g} Hz is above the {1 / dt:g} Hz physics rate", arg="rate")
    if not planned.feasible.all():
        warnings.warn(
            f"{int((~planned.feasible).sum())} planned steps need more than the KR5's joint speeds "
            "(see the plan's speed_ratio)",
            Kr5simWarning,
            stacklevel=2,
        )
    nstep = math.ceil((planned.samples.t[-1] + settle) / dt - 1e-9)
    t = np.arange(nstep) * dt
    q_cmd, ctrl, tick = servo_inputs(plant, planned.q, planned.samples.t, t, interp)
    qpos, qvel, sensors = (
        np.empty((nstep, 6)),
        np.empty((nstep, 6)),
        np.empty((nstep, plant.model.nsensordata)),
    )
    trace = Trace(t, tick, q_cmd, ctrl, qpos, qvel, sensors, path.poses_at(t))
    done, problem = _roll_out(plant, planned, trace, max_error_mm, speed_tolerance, progress)
    columns = _columns(plant, planned, trace, done)
    wall = time.perf_counter() - tic
    summary = summarize(columns, plant, planned, path, rate, servo, interp, wall, problem)
    log = SimLog(**columns, summary=summary, path=path).decimated(decimation)
    log.summary["decimation"] = decimation
    log.summary["logged_steps"] = len(log)
    written = tuple(log.write(log_base)) if log_base is not None else ()
    if problem:
        raise SimulationError(problem, log, written)
    return log


def _clock(planned: Plan) -> tuple[CartesianPath, float]:
    """The plan's path and control rate, checked: its samples must be the ticks of that clock."""
    samples = planned.samples
    if samples.path is None or samples.rate is None:
        raise InputError(
            "the plan was not sampled at a control rate: plan on sample(path, rate=HZ)", arg="planned"
        )
    rate, ticks = samples.rate, samples.t
    if not RATE_RANGE[0] <= rate <= RATE_RANGE[1]:
        warnings.warn(
            f"control rate {rate:g} Hz is outside the paper's {RATE_RANGE[0]:g}-{RATE_RANGE[1]:g} Hz",
            Kr5simWarning,
            stacklevel=3,
        )
    on_clock = len(ticks) == 1 or (
        np.allclose(ticks[:-1], np.arange(len(ticks) - 1) / rate, rtol=0, atol=1e-9)
        and 0 < ticks[-1] - ticks[-2] <= 1 / rate + 1e-9
    )
    if not on_clock:
        raise InputError(f"the plan's samples are not the ticks of a {rate:g} Hz clock", arg="planned")
    return samples.path, rate


def _check_args(
    interp: str, decimation: int, settle: float, max_error_mm: float, speed_tolerance: float | None
) -> None:
    check_interp(interp)
    if isinstance(decimation, bool) or not isinstance(decimation, int) or decimation < 1:
        raise InputError(f"must be a whole number >= 1, got {decimation!r}", arg="decimation")
    if not math.isfinite(settle) or settle < 0:
        raise InputError(f"settle time must be >= 0 s, got {settle}", arg="settle")
    if not max_error_mm > 0:
        raise InputError(f"must be > 0, got {max_error_mm}", arg="max_error_mm")
    if speed_tolerance is not None and not speed_tolerance > 0:
        raise InputError(f"must be > 0 or None, got {speed_tolerance}", arg="speed_tolerance")


def _roll_out(
    plant: Plant,
    planned: Plan,
    trace: Trace,
    max_error_mm: float,
    speed_tolerance: float | None,
    progress: Progress | None,
) -> tuple[int, str | None]:
    """Simulate chunk by chunk into `trace`; returns the steps done and why the run stopped (or None).

    A run that goes wrong ends at its first bad step.
    """
    nstep = len(trace.t)
    state = plant.reset(planned.q[0])
    chunk = max(1, round(CHUNK_S / plant.timestep))
    for start in range(0, nstep, chunk):
        stop = min(start + chunk, nstep)
        trace.qpos[start], trace.qvel[start] = state[1:7], state[7:13]
        states, sens = rollout.rollout(plant.model, plant.data, state, trace.ctrl[None, start:stop])
        trace.sensors[start:stop] = sens[0]
        trace.qpos[start + 1 : stop] = states[0, :-1, 1:7]
        trace.qvel[start + 1 : stop] = states[0, :-1, 7:13]
        state = states[0, -1]
        err = np.linalg.norm(
            trace.sensors[start:stop, plant.sensor_pos] - trace.desired[start:stop, :3, 3], axis=1
        )
        found = monitor.check(
            trace.t[start:stop],
            trace.qpos[start:stop],
            trace.qvel[start:stop],
            err * 1e3,
            plant.warnings(),
            planned.max_speed,
            max_error_mm,
            speed_tolerance,
        )
        if found is not None:
            row, message = found
            return start + row + 1, message
        if progress:
            progress(stop / nstep)
    return nstep, None


def _columns(plant: Plant, planned: Plan, trace: Trace, done: int) -> dict[str, Any]:
    """The log's columns (`LOG_FIELDS`) for physics steps 0 .. done - 1."""
    keep = slice(0, done)
    desired = trace.desired[keep]
    desired_quat = matrix_to_quat(desired[:, :3, :3])
    sensors = trace.sensors[keep]
    ee_pos, ee_quat = sensors[:, plant.sensor_pos], sensors[:, plant.sensor_quat]
    tick = trace.tick[keep]
    return {
        "t": trace.t[keep],
        "tick": tick,
        "q_cmd": trace.q_cmd[keep],
        "ctrl": trace.ctrl[keep],
        "q": trace.qpos[keep],
        "qdot": trace.qvel[keep],
        "force": sensors[:, plant.sensor_force],
        "ee_pos": ee_pos,
        "ee_quat": ee_quat,
        "desired_pos": desired[:, :3, 3],
        "desired_quat": desired_quat,
        "pos_err_mm": np.linalg.norm(ee_pos - desired[:, :3, 3], axis=1) * 1e3,
        "ori_err_deg": np.degrees(quat_angle(desired_quat, ee_quat)),
        "planner_err_mm": np.where(first_of_tick(tick), planned.pos_error[tick] * 1e3, np.nan),
    }


def summarize(
    log: dict[str, Any],
    plant: Plant,
    planned: Plan,
    path: CartesianPath,
    rate: float,
    servo: str,
    interp: str,
    wall: float,
    problem: str | None,
) -> RunSummary:
    """Headline numbers of a run from its log columns: errors, peaks against the KR5's limits, speed."""
    pos_mm, ori_deg = log["pos_err_mm"], log["ori_err_deg"]
    speed_peak = np.abs(log["qdot"]).max(axis=0)
    force_peak = np.abs(log["force"]).max(axis=0)
    sim_time = float(log["t"][-1] + plant.timestep)
    return {
        "pos_err_max_mm": float(pos_mm.max()),
        "pos_err_rms_mm": float(np.sqrt(np.mean(pos_mm**2))),
        "pos_err_final_mm": float(pos_mm[-1]),
        "ori_err_max_deg": float(ori_deg.max()),
        "ori_err_rms_deg": float(np.sqrt(np.mean(ori_deg**2))),
        "ori_err_final_deg": float(ori_deg[-1]),
        "planner_err_max_mm": float(planned.pos_error.max() * 1e3),
        "joint_speed_peak_deg_s": np.degrees(speed_peak).tolist(),
        "joint_speed_peak_ratio": float((speed_peak / planned.max_speed).max()),
        "torque_peak_nm": force_peak.tolist(),
        "torque_peak_ratio": float((force_peak / plant.force_limit).max()),
        "infeasible_steps": int((~planned.feasible).sum()),
        "path": path.name,
        "planner": planned.planner,
        "criterion": planned.criterion,
        "rate_hz": rate,
        "interp": interp,
        "servo": servo,
        "speed_m_s": float(path.speeds.max()),
        "path_duration_s": path.duration,
        "sim_time_s": sim_time,
        "physics_steps": round(sim_time / plant.timestep),
        "logged_steps": len(pos_mm),
        "wall_time_s": wall,
        "realtime_factor": float(sim_time / wall) if wall > 0 else float("inf"),
        "stopped": problem,
        "mujoco_warnings": plant.warnings(),
        "tool_offset_m": planned.tool_offset,
        "decimation": 1,
    }
