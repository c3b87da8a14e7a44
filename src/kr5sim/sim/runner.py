"""Running a plan in MuJoCo: the plant starts at rest at the plan's first configuration (qpos = ctrl,
qvel = 0), the control law (`kr5sim.sim.control`) turns the plan's targets into servo inputs, and
MuJoCo's C rollout simulates them one chunk (`CHUNK_S`) at a time, checked by the monitor after each.

Memory does not grow with the run's length: each chunk's inputs, desired poses and states are made,
checked, summarised and (every `decimation`-th step) kept (`RowFile`: in memory up to `SPILL_ROWS`
rows, beyond that in an unnamed temporary file that the returned log's arrays map) and streamed to
the log files before the next. A run whose kept rows would exceed `log_budget_mb`, or the temporary
folder's free space, is refused before it starts.

The plan carries what the run must agree with: its samples' path and control rate, and the tool it
was planned for.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
import warnings
from contextlib import ExitStack
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance
from kr5sim.errors import ContactError, InputError, Kr5simWarning
from kr5sim.geometry import matrix_to_quat, quat_angle
from kr5sim.planning import CartesianPath, Plan
from kr5sim.sim import monitor
from kr5sim.sim.clearance import ContactWatch, plan_clearance
from kr5sim.sim.collisions import obstacles_of
from kr5sim.sim.engines import Chunks, engine
from kr5sim.sim.log import ROW_BYTES, SPILL_ROWS, LogFiles, SimLog, check_log_target
from kr5sim.sim.monitor import Stop
from kr5sim.sim.options import Progress, SimOptions
from kr5sim.sim.plant import DEFAULT_SERVO, SERVOS, Plant
from kr5sim.sim.plant_presets import load_plant
from kr5sim.sim.recorder import Recorder

Array = NDArray[np.float64]

RATE_RANGE = (10.0, 50.0)  # [Hz] the paper's controller update rates; others run with a warning
"""The paper's controller update rates [Hz]; others run with a warning."""
CHUNK_S = 2.0  # [s] simulated per rollout call (checks, progress and log writes between chunks)


def simulate(planned: Plan, options: SimOptions | None = None, **changes: Any) -> SimLog:
    """Simulate a plan made on `sample(path, rate=...)` with `options` (`SimOptions`; `changes` on top,
    e.g. `simulate(plan, servo="pd")`); returns the log (and writes it if asked).

    Args:
        planned: the plan (`plan`), made on `sample(path, rate=...)`
        options: the simulation's options; None: `SimOptions()`
        **changes: `SimOptions` fields replaced on top of `options`

    Raises:
        SimulationError: the run stopped, with the log until then on the exception (and written, with
            `log_path`) and the simulated time and tick it stopped at (`.t`, `.tick`), as one of:
            DivergedError (the state not finite, a MuJoCo warning, the end-effector beyond
            `max_error_mm`), InfeasibleError (a joint faster than `speed_tolerance` times its
            maximum), ContactError (a contact) or ControllerError (the controller failed).
    """
    o = (options or SimOptions()).replace(**changes) if changes else (options or SimOptions())
    tic = time.perf_counter()
    instance(planned, Plan, "planned", "from kr5sim.plan")
    log_base = None if o.log_path is None else check_log_target(o.log_path)
    arm = _plant(planned, o)
    watch = ContactWatch(arm.model, plan_clearance(planned).distance, bool(o.allow_collision))
    path, rate, nstep = _steps(planned, arm, o.settle, o.decimation, o.log_budget_mb)
    name, chosen, chunks, errors = engine(
        arm, planned, o.interp, o.controller, dict(o.controller_options or {}), o.tick_budget_s
    )
    robot = planned.planner_robot()
    with ExitStack() as stack:
        recorder = Recorder(nstep, o.decimation, errors, robot)
        stack.callback(recorder.close)
        files = None if log_base is None else stack.enter_context(LogFiles(log_base, bool(o.log_kuka)))
        checks = ((o.max_error_mm, o.speed_tolerance, name), watch)
        stop = _roll_out(arm, chunks(nstep, CHUNK_S), path, planned, recorder, files, checks, o.progress)
        wall = time.perf_counter() - tic
        setup = (rate, arm.servo, o.interp, name, chosen)
        summary = recorder.summary(arm, planned, path, setup, wall, None if stop is None else stop.message)
        summary["contacts"] = watch.summary()
        if o.config is not None:
            summary["config"] = dict(o.config)
        log = recorder.log(summary, path)
        written = () if files is None else tuple(files.finish(log, recorder.kept.read))
    if stop is not None:
        raise stop.error(log, written)
    return log


def _steps(
    planned: Plan, arm: Plant, settle: float, decimation: int, budget_mb: float
) -> tuple[CartesianPath, float, int]:
    """The plan's path and control rate, checked, and the physics steps the run takes (within the
    log's memory budget); a Kr5simWarning where the plan is faster than the joints."""
    path, rate = _clock(planned, arm.timestep)
    nstep = math.ceil((planned.samples.t[-1] + settle) / arm.timestep - 1e-9)
    _check_budget(nstep, decimation, arm.timestep, budget_mb)
    _warn_if_infeasible(planned)
    return path, rate, nstep


def _plant(planned: Plan, o: SimOptions) -> Plant:
    """The simulated arm for the plan's tool: the plant's options, the servo (None: the plant's, else
    `DEFAULT_SERVO`), the payload and what the controller believes of it."""
    options = load_plant(o.plant)
    obstacles = obstacles_of(planned.samples.path)
    if options.servo is not None and options.servo not in SERVOS:
        raise InputError(
            f"plant {options.name!r} asks for servo {options.servo!r}; choose one of {', '.join(SERVOS)}",
            arg="plant",
        )
    servo = o.servo or options.servo or DEFAULT_SERVO
    return Plant(planned.tool, servo, o.payload, o.believed_payload, options, obstacles)


def _warn_if_infeasible(planned: Plan) -> None:
    """A Kr5simWarning (for `simulate`'s caller) where the plan asks more than the joints' speeds."""
    if not planned.feasible.all():
        warnings.warn(
            f"{int((~planned.feasible).sum())} planned steps need more than the KR5's joint speeds "
            "(see the plan's speed_ratio)",
            Kr5simWarning,
            stacklevel=4,
        )


def _clock(planned: Plan, dt: float) -> tuple[CartesianPath, float]:
    """The plan's path and control rate, checked: its samples must be the ticks of that clock, no
    faster than the physics step `dt` [s]."""
    samples = planned.samples
    if samples.path is None or samples.rate is None:
        raise InputError(
            "the plan was not sampled at a control rate: plan on sample(path, rate=HZ)", arg="planned"
        )
    rate, ticks = samples.rate, samples.t
    if rate > 1.0 / dt:
        raise InputError(f"control rate {rate:g} Hz is above the {1 / dt:g} Hz physics rate", arg="rate")
    if not RATE_RANGE[0] <= rate <= RATE_RANGE[1]:
        warnings.warn(
            f"control rate {rate:g} Hz is outside the paper's {RATE_RANGE[0]:g}-{RATE_RANGE[1]:g} Hz",
            Kr5simWarning,
            stacklevel=4,
        )
    on_clock = len(ticks) == 1 or (
        np.allclose(ticks[:-1], np.arange(len(ticks) - 1) / rate, rtol=0, atol=1e-9)
        and 0 < ticks[-1] - ticks[-2] <= 1 / rate + 1e-9
    )
    if not on_clock:
        raise InputError(f"the plan's samples are not the ticks of a {rate:g} Hz clock", arg="planned")
    return samples.path, rate


def _check_budget(nstep: int, decimation: int, dt: float, budget_mb: float) -> None:
    """InputError before a run whose kept log would not fit in `budget_mb` or, when its rows go to a
    temporary file (more than `SPILL_ROWS`), in the temporary folder's free space; it says how to
    shorten the run."""
    rows = -(-nstep // decimation)
    need_mb = rows * ROW_BYTES / 1e6
    folder = tempfile.gettempdir()
    free_mb = shutil.disk_usage(folder).free / 1e6 if rows > SPILL_ROWS else math.inf
    room_mb = min(budget_mb, free_mb)
    if need_mb > room_mb:
        room = (
            f"over the {budget_mb:g} MB budget for the log"
            if budget_mb <= free_mb
            else f"more than the {free_mb:,.0f} MB free in the temporary folder {folder} (TMPDIR)"
        )
        enough = math.ceil(nstep * ROW_BYTES / 1e6 / max(room_mb, ROW_BYTES / 1e6))
        logging = "logging every step" if decimation == 1 else f"logging one step in {decimation}"
        raise InputError(
            f"the run is {nstep:,} physics steps ({nstep * dt:,.1f} s simulated); {logging} keeps"
            f" {rows:,} rows, {need_mb:,.0f} MB, {room}: log one step in {enough} or fewer,"
            " or shorten the run (its duration or speed, the settle time)",
            arg="decimation",
            value=decimation,
        )


def _roll_out(
    plant: Plant,
    chunks: Chunks,
    path: CartesianPath,
    planned: Plan,
    recorder: Recorder,
    files: LogFiles | None,
    checks: tuple[tuple[float, float | None, str], ContactWatch],
    progress: Progress | None,
) -> Stop | None:
    """Check and keep the engine's chunks in the recorder (and the log files); returns why the run
    stopped, or None. A run that goes wrong ends at its first bad step."""
    nstep = recorder.nstep
    (max_error_mm, speed_tolerance, controller), watch = checks
    for chunk, stopped in chunks:
        t, qpos, qvel = chunk["t"], chunk["q"], chunk["qdot"]
        if len(t):
            columns = _columns(plant, chunk, path.poses_at(t))
            found = monitor.check(
                t,
                qpos,
                qvel,
                columns["pos_err_mm"],
                plant.warnings(),
                planned.max_speed,
                max_error_mm,
                speed_tolerance,
                controller,
                chunk["tick"],
            )
            touching, k, collision = watch.look(chunk, columns["pos_err_mm"])
            columns.update(touching)
            if k is not None and (found is None or k < found[0]):
                found = (k, _contact(watch, chunk, k, str(collision)))
            end = len(t) if found is None else found[0] + 1  # the log ends at the first bad step ...
            while end and not (np.isfinite(qpos[end - 1]).all() and np.isfinite(qvel[end - 1]).all()):
                end -= 1  # ... or, if that is not finite, at the last finite one
            watch.keep(end)
            kept = recorder.add({name: value[:end] for name, value in columns.items()})
            if files is not None:
                files.append(kept)
            if found is not None:
                return found[1]
        if stopped is not None:
            return stopped
        if progress:
            progress(recorder.steps / nstep)
    return None


def _contact(watch: ContactWatch, chunk: dict[str, NDArray[Any]], k: int, message: str) -> Stop:
    """The stop at the chunk's row k, where the watch found the first contact (`message`)."""
    data = next(
        {"pair": pair, "depth_mm": depth, "force_n": force}
        for row, _, pair, depth, force in watch.pending
        if row == k
    )
    return Stop(ContactError, message, float(chunk["t"][k]), int(chunk["tick"][k]), data)


def _columns(plant: Plant, chunk: dict[str, NDArray[Any]], desired: Array) -> dict[str, Array]:
    """A chunk's log columns (`LOG_FIELDS` but the planner's error, which the recorder adds)."""
    desired_quat = matrix_to_quat(desired[:, :3, :3])
    sensors = chunk["sensors"]
    ee_pos, ee_quat = sensors[:, plant.sensor_pos], sensors[:, plant.sensor_quat]
    return {
        "t": chunk["t"],
        "tick": chunk["tick"],
        "q_cmd": chunk["q_cmd"],
        "ctrl": chunk["ctrl"],
        "q": chunk["q"],
        "qdot": chunk["qdot"],
        "force": sensors[:, plant.sensor_force],
        "ee_pos": ee_pos,
        "ee_quat": ee_quat,
        "desired_pos": desired[:, :3, 3],
        "desired_quat": desired_quat,
        "pos_err_mm": np.linalg.norm(ee_pos - desired[:, :3, 3], axis=1) * 1e3,
        "ori_err_deg": np.degrees(quat_angle(desired_quat, ee_quat)),
    }
