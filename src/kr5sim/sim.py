"""Position-controlled MuJoCo simulation: a planner's joint targets, at a control rate, drive the servos.

The scene (`models/scene.xml`, with the tool offset applied to the `ee` site) starts at rest at the
plan's first configuration (qpos = ctrl, qvel = 0). The control clock ticks at t_k = k / rate, with
a last target at the path's end time; the plan gives the target q_k of every tick. Between ticks, at
the physics rate (2 ms), the command is

- `hold`: q_k from t_k until the next tick (a zero-order hold, as the paper's controller);
- `linear`: q_k + (t - t_k) / (t_(k+1) - t_k) (q_(k+1) - q_k), the planner running one tick ahead.

Servo modes (gains from the MJCF: kp = 30000 / 3000 N m/rad on A1-3 / A4-6, kv from dampratio 1):

- `pd`: the plain position servo, tau = kp (q_cmd - q) - kv qdot, no gravity compensation;
- `pd-ff`: plus velocity feed-forward, tau = kp (q_cmd - q) + kv (qdot_cmd - qdot), qdot_cmd the
  planned joint velocity (q_(k+1) - q_k) rate of the current tick. It is fed through the servo's own
  input, ctrl = q_cmd + (kv / kp) qdot_cmd, so the force limits still apply;
- `pd-ff-g`: plus MuJoCo's gravity compensation routed through the actuators (`gravcomp` with
  `actuatorgravcomp`), so it too counts against the force limits;
- `pd-id` (default, the best tracking on profiles that accelerate smoothly): the position servo plus
  velocity feed-forward plus the inverse-dynamics torque of the planned motion (MuJoCo's mj_inverse:
  inertia, Coriolis, gravity, joint damping) from the targets' central differences at each tick,
  interpolated between ticks like the position. MuJoCo's gravcomp is off (gravity is in the torque).

The paper's constant speed starts and stops with a velocity step no arm can follow, so `run` (and
`kr5sim run`) time the paper's paths with a trapezoidal profile at `DEFAULT_ACCEL` unless told
otherwise (accel 0: the paper's constant speed).

The planners here use their own commanded angles (none reads the measured state), so running them
tick by tick inside the loop gives exactly the precomputed plan: the runner plans first, then
simulates in chunks with MuJoCo's C rollout, and logs every physics step (or every `decimation`-th).
"""

from __future__ import annotations

import io
import json
import math
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import NDArray

from kr5sim.errors import InputError, Kr5simError
from kr5sim.files import atomic_path
from kr5sim.model import load_mjmodel
from kr5sim.paths import Path as CartesianPath
from kr5sim.paths import Samples, sample
from kr5sim.planners import Plan, plan
from kr5sim.progress import Progress
from kr5sim.robot import KR5
from kr5sim.rotations import matrix_to_quat, quat_angle
from kr5sim.tasks import BUILTIN, load_path, retime

Array = NDArray[np.float64]

SERVOS = ("pd", "pd-ff", "pd-ff-g", "pd-id")
DEFAULT_SERVO = "pd-id"
DEFAULT_ACCEL = 1.0  # [m/s^2] run's profile for the built-in paths (a LIN move's ramp); 0: constant speed
INTERPOLATIONS = ("hold", "linear")
RATE_RANGE = (10.0, 50.0)  # [Hz] the paper's controller update rates; others run with a warning
SETTLE_S = 0.5  # [s] simulated after the last tick, holding the final target
MAX_ERROR_MM = 100.0  # a run whose end-effector strays this far from the path has diverged
SPEED_TOLERANCE = 1.1  # a joint faster than this times the KR5's maximum speed is infeasible
CHUNK_S = 1.0  # [s] simulated per rollout call (checks and progress between chunks)
LOG_FIELDS = (
    "t", "tick", "q_cmd", "ctrl", "q", "qdot", "force", "ee_pos", "ee_quat",
    "desired_pos", "desired_quat", "pos_err_mm", "ori_err_deg", "planner_err_mm",
)  # fmt: skip


class SimulationError(Kr5simError):
    """The simulation diverged or became infeasible; `log` holds what was simulated until then."""

    def __init__(self, message: str, log: SimLog | None = None) -> None:
        self.log = log
        super().__init__(message)


@dataclass(frozen=True)
class SimLog:
    """Per logged physics step (M of them), SI units unless named otherwise.

    Attributes:
        t: (M,) time [s]; tick: (M,) the control tick in force.
        q_cmd: (M, 6) the position command [rad]; ctrl: (M, 6) the servo input (with feed-forward).
        q, qdot: (M, 6) measured joint angles [rad] and speeds [rad/s].
        force: (M, 6) actuator forces [N m].
        ee_pos, ee_quat: (M, 3) [m] and (M, 4) (w, x, y, z): the `ee` site, from MuJoCo's sensors.
        desired_pos, desired_quat: the path's pose at t.
        pos_err_mm, ori_err_deg: (M,) end-effector tracking error.
        planner_err_mm: (M,) the planner's own kinematic error at its tick's first step, else NaN.
        summary: JSON-ready headline numbers (see `summarize`).
        path: the Cartesian path the run followed.
    """

    t: Array
    tick: NDArray[np.int_]
    q_cmd: Array
    ctrl: Array
    q: Array
    qdot: Array
    force: Array
    ee_pos: Array
    ee_quat: Array
    desired_pos: Array
    desired_quat: Array
    pos_err_mm: Array
    ori_err_deg: Array
    planner_err_mm: Array
    summary: dict[str, Any] = field(default_factory=dict)
    path: CartesianPath | None = None  # the path simulated (for rendering); not written to files

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self) -> dict[str, Array]:
        """The logged columns by name."""
        return {name: getattr(self, name) for name in LOG_FIELDS}

    def decimated(self, every: int) -> SimLog:
        """Every `every`-th step; the planner's error moves to the first kept step of each tick."""
        if every == 1:
            return self
        rows = slice(0, len(self.t), every)
        columns: dict[str, Any] = {name: value[rows] for name, value in self.arrays().items()}
        per_tick = np.full(int(self.tick.max()) + 1, np.nan)
        first = np.isfinite(self.planner_err_mm)
        per_tick[self.tick[first]] = self.planner_err_mm[first]
        kept = self.tick[rows]
        columns["planner_err_mm"] = np.where(_first_of_tick(kept), per_tick[kept], np.nan)
        return SimLog(**columns, summary=self.summary, path=self.path)

    def write(self, target: str | Path) -> list[Path]:
        """Write `<target>.csv`, `<target>.npz` and `<target>.json` (the summary), each atomically.

        A suffix .csv, .npz or .json on `target` is dropped first.
        """
        base = check_log_target(target)
        files = [base.with_name(base.name + suffix) for suffix in (".csv", ".npz", ".json")]
        # all three are written first, then renamed in place (the summary last): never a mixed set
        with ExitStack() as stack:
            summary_tmp = stack.enter_context(atomic_path(files[2]))
            npz_tmp = stack.enter_context(atomic_path(files[1]))
            csv_tmp = stack.enter_context(atomic_path(files[0]))
            csv_tmp.write_text(self._csv(), encoding="utf-8")
            with npz_tmp.open("wb") as fh:
                columns: dict[str, Any] = {**self.arrays(), "summary": np.array(json.dumps(self.summary))}
                np.savez(fh, allow_pickle=False, **columns)
            summary_tmp.write_text(json.dumps(self.summary, indent=2) + "\n", encoding="utf-8")
        return files

    def _csv(self) -> str:
        """One row per logged step; vectors as name0, name1, ...; NaN (no planner error) as nan."""
        header, cols = [], []
        for name, arr in self.arrays().items():
            arr2 = arr.reshape(len(self.t), -1)
            width = arr2.shape[1]
            header += [name] if width == 1 else [f"{name}{i}" for i in range(width)]
            cols.append(arr2.astype(np.float64))
        buf = io.StringIO()
        np.savetxt(buf, np.hstack(cols), fmt="%.17g", delimiter=",", header=",".join(header), comments="")
        return buf.getvalue()


@lru_cache(maxsize=16)
def compiled_scene(tool_offset: float, gravcomp: bool) -> mujoco.MjModel:
    """The compiled scene for a tool offset, with or without MuJoCo's gravity compensation.

    Compiling takes ~20 ms, so runs share it; nothing changes the model after this.
    """
    model = load_mjmodel(tool_offset=tool_offset)
    if not gravcomp:
        model.body_gravcomp[:] = 0.0
    return model


def _first_of_tick(tick: NDArray[np.int_]) -> NDArray[np.bool_]:
    first = np.ones(len(tick), dtype=bool)
    first[1:] = tick[1:] != tick[:-1]
    return first


class Servo:
    """The MuJoCo scene with its servos set up for one mode."""

    def __init__(self, tool_offset: float = 0.0, servo: str = DEFAULT_SERVO) -> None:
        if servo not in SERVOS:
            raise InputError(f"unknown servo mode {servo!r}; choose one of {', '.join(SERVOS)}")
        self.servo = servo
        # without pd-ff-g gravity is either not compensated or in the inverse dynamics
        self.model = compiled_scene(float(tool_offset), servo == "pd-ff-g")
        self.data = mujoco.MjData(self.model)
        self.kp = self.model.actuator_gainprm[:, 0].copy()
        self.kv = -self.model.actuator_biasprm[:, 2].copy()
        self.force_limit = np.abs(self.model.actuator_forcerange).max(axis=1)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        names = ["ee_pos", "ee_quat", *(f"force{i}" for i in range(1, 7))]
        adr = [self.model.sensor(n).adr[0] for n in names]
        self.sensor_pos = slice(adr[0], adr[0] + 3)
        self.sensor_quat = slice(adr[1], adr[1] + 4)
        self.sensor_force = np.array(adr[2:])

    def reset(self, q0: Array) -> Array:
        """At rest at q0 with ctrl = q0; returns the physics state vector."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        self.data.ctrl[:] = q0
        mujoco.mj_forward(self.model, self.data)
        state = np.empty(mujoco.mj_stateSize(self.model, self.spec))
        mujoco.mj_getState(self.model, self.data, state, self.spec)
        return state

    def controls(
        self, plan_q: Array, ticks: Array, t: Array, interp: str
    ) -> tuple[Array, Array, NDArray[np.int_]]:
        """Position command, servo input and tick at physics times t for targets at tick times."""
        q_cmd, qd_cmd, tick = commands(plan_q, ticks, t, interp)
        if self.servo == "pd":
            return q_cmd, q_cmd, tick
        ctrl = q_cmd + (self.kv / self.kp) * qd_cmd  # velocity feed-forward through the servo input
        if self.servo == "pd-id":
            ctrl = ctrl + feedforward_torque(self, plan_q, ticks, t, interp) / self.kp
        return q_cmd, ctrl, tick

    def inverse_dynamics(self, q: Array, qdot: Array, qacc: Array) -> Array:
        """Joint torques (n, 6) [N m] that give accelerations qacc at (q, qdot), all (n, 6): inertia,
        Coriolis, gravity and joint damping (MuJoCo's mj_inverse). Uses this servo's MjData: call
        `reset` afterwards."""
        scratch = self.data
        out = np.empty_like(q)
        for k in range(len(q)):
            scratch.qpos[:], scratch.qvel[:], scratch.qacc[:] = q[k], qdot[k], qacc[k]
            mujoco.mj_inverse(self.model, scratch)
            out[k] = scratch.qfrc_inverse
        return out

    def warnings(self) -> list[str]:
        """MuJoCo warnings raised so far, as 'NAME x count'."""
        out = []
        for i in range(len(self.data.warning)):
            if self.data.warning[i].number:
                out.append(f"{mujoco.mjtWarning(i).name} x {self.data.warning[i].number}")
        return out


def commands(plan_q: Array, ticks: Array, t: Array, interp: str) -> tuple[Array, Array, NDArray[np.int_]]:
    """Position command, velocity command [rad/s] and tick index at physics times t (n,) [s], for
    targets plan_q (K, 6) at tick times `ticks` (K,) [s]."""
    last = len(plan_q) - 1
    tick = np.clip(np.searchsorted(ticks, t + 1e-9, side="right") - 1, 0, last)
    nxt = np.minimum(tick + 1, last)
    span = np.where(nxt > tick, ticks[nxt] - ticks[tick], np.inf)[:, None]
    step = plan_q[nxt] - plan_q[tick]
    if interp == "linear":
        frac = np.clip((t - ticks[tick])[:, None] / span, 0.0, 1.0)
        q_cmd = plan_q[tick] + frac * step
    else:
        q_cmd = plan_q[tick].copy()
    return q_cmd, step / span, tick


def feedforward_torque(sim: Servo, plan_q: Array, ticks: Array, t: Array, interp: str) -> Array:
    """`pd-id`'s torque [N m] at physics times t: the inverse dynamics of the planned motion.

    At each tick k: q_k and the targets' central-difference velocity and acceleration (for uneven
    spacing), at rest before the start and after the end; between ticks the torque is interpolated
    like the position command, so `linear` uses the torque of the next tick, which needs the target
    two ticks ahead (the plan is known in advance).
    """
    h = np.diff(ticks)
    h_prev, h_next = np.concatenate([h[:1], h]), np.concatenate([h, h[-1:]])
    padded = np.vstack([plan_q[:1], plan_q, plan_q[-1:]])
    back = (padded[1:-1] - padded[:-2]) / h_prev[:, None]
    ahead = (padded[2:] - padded[1:-1]) / h_next[:, None]
    qdot = (back * h_next[:, None] + ahead * h_prev[:, None]) / (h_prev + h_next)[:, None]
    qacc = 2.0 * (ahead - back) / (h_prev + h_next)[:, None]
    qdot[-1] = qacc[-1] = 0.0  # the end pose, held
    torque = sim.inverse_dynamics(plan_q, qdot, qacc)
    tau, _, _ = commands(torque, ticks, t, interp)
    return tau


def simulate(
    planned: Plan,
    path: CartesianPath,
    rate: float,
    servo: str = DEFAULT_SERVO,
    interp: str = "linear",
    tool_offset: float = 0.0,
    decimation: int = 1,
    settle: float = SETTLE_S,
    max_error_mm: float = MAX_ERROR_MM,
    speed_tolerance: float | None = SPEED_TOLERANCE,
    log_path: str | Path | None = None,
    progress: bool = False,
) -> SimLog:
    """Simulate a plan made on `sample(path, rate=rate)`; returns the log (and writes it if asked).

    Raises:
        SimulationError: the state stopped being finite, the end-effector strayed more than
            `max_error_mm` from the path, a joint ran faster than `speed_tolerance` times its
            maximum speed (None: no check), or MuJoCo raised a warning. The log until then is on the
            exception and, with `log_path`, written.
    """
    tic = time.perf_counter()
    _check_args(rate, interp, decimation, settle, max_error_mm, speed_tolerance)
    log_base = None if log_path is None else check_log_target(log_path)
    ticks = planned.samples.t
    on_clock = len(ticks) == 1 or (
        np.allclose(ticks[:-1], np.arange(len(ticks) - 1) / rate, rtol=0, atol=1e-9)
        and 0 < ticks[-1] - ticks[-2] <= 1 / rate + 1e-9
    )
    if not on_clock:
        raise InputError(f"the plan was not sampled at {rate:g} Hz: plan with sample(path, rate={rate:g})")
    sim = Servo(tool_offset, servo)
    dt = sim.model.opt.timestep
    if rate > 1.0 / dt:
        raise InputError(f"control rate {rate:g} Hz is above the {1 / dt:g} Hz physics rate")
    nstep = math.ceil((ticks[-1] + settle) / dt - 1e-9)
    t = np.arange(nstep) * dt
    q_cmd, ctrl, tick = sim.controls(planned.q, ticks, t, interp)
    state = sim.reset(planned.q[0])
    desired = _desired(path, t)
    qpos, qvel = np.empty((nstep, 6)), np.empty((nstep, 6))
    sensors = np.empty((nstep, sim.model.nsensordata))
    chunk = max(1, round(CHUNK_S / dt))
    bar = Progress("simulating", nstep) if progress else None
    problem = None
    done = 0
    for start in range(0, nstep, chunk):
        stop = min(start + chunk, nstep)
        qpos[start], qvel[start] = state[1:7], state[7:13]
        states, sens = rollout.rollout(sim.model, sim.data, state, ctrl[None, start:stop])
        states, sens = states[0], sens[0]
        sensors[start:stop] = sens
        qpos[start + 1 : stop] = states[:-1, 1:7]
        qvel[start + 1 : stop] = states[:-1, 7:13]
        state = states[-1]
        done = stop
        problem, bad = _check_chunk(
            sim, planned, desired, t, qpos, qvel, sensors, start, stop, max_error_mm, speed_tolerance
        )
        if problem:
            done = bad + 1  # the log ends at the first bad step
            break
        if bar:
            bar.update(stop)
    if bar:
        bar.done()
    full = _make_log(sim, planned, desired, t, tick, q_cmd, ctrl, qpos, qvel, sensors, done)
    wall = time.perf_counter() - tic
    summary = summarize(full, sim, planned, path, rate, servo, interp, wall, t[done - 1] + dt, problem)
    summary["tool_offset_m"] = tool_offset
    summary["decimation"] = decimation
    kept = full.decimated(decimation)
    summary["logged_steps"] = len(kept)
    log = SimLog(**{**kept.__dict__, "summary": summary, "path": path})
    if log_base is not None:
        log.write(log_base)
    if problem:
        raise SimulationError(problem, log)
    return log


def check_log_target(target: str | Path) -> Path:
    """The base name of a run's log files (PATH.csv, PATH.npz, PATH.json), checked before simulating."""
    text = str(target)
    base = Path(text)
    if base.suffix.lower() in (".csv", ".npz", ".json"):
        base = base.with_suffix("")
    if not text.strip() or not base.name or text.endswith(("/", "\\")) or base.is_dir():
        raise InputError(f"--log {text!r}: give a file name without suffix, e.g. renders/run (not a folder)")
    return base


def _check_args(
    rate: float,
    interp: str,
    decimation: int,
    settle: float,
    max_error_mm: float,
    speed_tolerance: float | None,
) -> None:
    if not math.isfinite(rate) or rate <= 0:
        raise InputError(f"control rate must be > 0 Hz, got {rate}")
    if not RATE_RANGE[0] <= rate <= RATE_RANGE[1]:
        print(
            f"kr5sim: warning: control rate {rate:g} Hz is outside the paper's "
            f"{RATE_RANGE[0]:g}-{RATE_RANGE[1]:g} Hz",
            file=sys.stderr,
        )
    if interp not in INTERPOLATIONS:
        raise InputError(f"unknown interpolation {interp!r}; choose one of {', '.join(INTERPOLATIONS)}")
    if isinstance(decimation, bool) or not isinstance(decimation, int) or decimation < 1:
        raise InputError(f"decimation must be a whole number >= 1, got {decimation!r}")
    if not math.isfinite(settle) or settle < 0:
        raise InputError(f"settle time must be >= 0 s, got {settle}")
    if not max_error_mm > 0:
        raise InputError(f"max_error_mm must be > 0, got {max_error_mm}")
    if speed_tolerance is not None and not speed_tolerance > 0:
        raise InputError(f"speed_tolerance must be > 0 or None, got {speed_tolerance}")


def _desired(path: CartesianPath, t: Array) -> Array:
    """The path's poses (n, 4, 4) at times t."""
    s, _ = path.timing(t)
    poses, _, _, _ = path.evaluate(s)
    return poses


def _check_chunk(
    sim: Servo,
    planned: Plan,
    desired: Array,
    t: Array,
    qpos: Array,
    qvel: Array,
    sensors: Array,
    start: int,
    stop: int,
    max_error_mm: float,
    speed_tolerance: float | None,
) -> tuple[str | None, int]:
    """Why the run must stop within steps start..stop, and the first bad step; (None, stop) if fine.

    The earliest problem wins; its numbers are those at that step.
    """
    found: list[tuple[int, str]] = []
    finite = np.isfinite(qpos[start:stop]).all(axis=1) & np.isfinite(qvel[start:stop]).all(axis=1)
    if not finite.all():
        k = start + int(np.argmin(finite))
        found.append((k, f"diverged: the simulation state is not finite at t = {t[k]:.3f} s"))
    warnings = sim.warnings()
    if warnings:  # MuJoCo resets an unstable state; the chunk's end is as exact as we know
        found.append(
            (stop - 1, f"diverged: MuJoCo warnings by t = {t[stop - 1]:.3f} s: {', '.join(warnings)}")
        )
    err = np.linalg.norm(sensors[start:stop, sim.sensor_pos] - desired[start:stop, :3, 3], axis=1) * 1e3
    if err.max() > max_error_mm:
        row = int(np.argmax(err > max_error_mm))
        found.append(
            (
                start + row,
                f"diverged: the end-effector is {err[row]:.1f} mm off the path at t = {t[start + row]:.3f} s"
                f" (limit {max_error_mm:g} mm)",
            )
        )
    if speed_tolerance is not None:
        ratio = np.abs(qvel[start:stop]) / planned.max_speed
        if ratio.max() > speed_tolerance:  # the first step over the limit, and its fastest joint
            row = int(np.argmax((ratio > speed_tolerance).any(axis=1)))
            joint = int(np.argmax(ratio[row]))
            fastest = np.degrees(abs(qvel[start + row, joint]))
            found.append(
                (
                    start + row,
                    f"infeasible: joint A{joint + 1} moves at {fastest:.0f} deg/s"
                    f" at t = {t[start + row]:.3f} s,"
                    f" {ratio[row, joint]:.2f}x the KR5's maximum {np.degrees(planned.max_speed[joint]):.0f}"
                    " deg/s; slow the path down (--speed)",
                )
            )
    if not found:
        return None, stop
    k, message = min(found)
    return message, k


def _make_log(
    sim: Servo,
    planned: Plan,
    desired_all: Array,
    t: Array,
    tick: NDArray[np.int_],
    q_cmd: Array,
    ctrl: Array,
    qpos: Array,
    qvel: Array,
    sensors: Array,
    done: int,
) -> SimLog:
    """The log of physics steps 0 .. done - 1."""
    keep = slice(0, done)
    desired = desired_all[keep]
    desired_quat = matrix_to_quat(desired[:, :3, :3])
    ee_pos = sensors[keep][:, sim.sensor_pos]
    ee_quat = sensors[keep][:, sim.sensor_quat]
    planner_err = np.where(_first_of_tick(tick[keep]), planned.pos_error[tick[keep]] * 1e3, np.nan)
    return SimLog(
        t=t[keep],
        tick=tick[keep],
        q_cmd=q_cmd[keep],
        ctrl=ctrl[keep],
        q=qpos[keep],
        qdot=qvel[keep],
        force=sensors[keep][:, sim.sensor_force],
        ee_pos=ee_pos,
        ee_quat=ee_quat,
        desired_pos=desired[:, :3, 3],
        desired_quat=desired_quat,
        pos_err_mm=np.linalg.norm(ee_pos - desired[:, :3, 3], axis=1) * 1e3,
        ori_err_deg=np.degrees(quat_angle(desired_quat, ee_quat)),
        planner_err_mm=planner_err,
    )


def summarize(
    log: SimLog,
    sim: Servo,
    planned: Plan,
    path: CartesianPath,
    rate: float,
    servo: str,
    interp: str,
    wall: float,
    sim_time: float,
    problem: str | None,
) -> dict[str, Any]:
    """Headline numbers of a run: errors, peaks against the KR5's limits, speed of the simulation."""
    speed_peak = np.abs(log.qdot).max(axis=0)
    force_peak = np.abs(log.force).max(axis=0)
    return {
        "pos_err_max_mm": float(log.pos_err_mm.max()),
        "pos_err_rms_mm": float(np.sqrt(np.mean(log.pos_err_mm**2))),
        "pos_err_final_mm": float(log.pos_err_mm[-1]),
        "ori_err_max_deg": float(log.ori_err_deg.max()),
        "ori_err_rms_deg": float(np.sqrt(np.mean(log.ori_err_deg**2))),
        "ori_err_final_deg": float(log.ori_err_deg[-1]),
        "planner_err_max_mm": float(planned.pos_error.max() * 1e3),
        "joint_speed_peak_deg_s": np.degrees(speed_peak).tolist(),
        "joint_speed_peak_ratio": float((speed_peak / planned.max_speed).max()),
        "torque_peak_nm": force_peak.tolist(),
        "torque_peak_ratio": float((force_peak / sim.force_limit).max()),
        "infeasible_steps": int((~planned.feasible).sum()),
        "path": path.name,
        "planner": planned.planner,
        "criterion": planned.criterion,
        "rate_hz": rate,
        "interp": interp,
        "servo": servo,
        "speed_m_s": float(path.speeds.max()),
        "path_duration_s": path.duration,
        "sim_time_s": float(sim_time),
        "physics_steps": round(sim_time / sim.model.opt.timestep),
        "logged_steps": len(log),
        "wall_time_s": wall,
        "realtime_factor": float(sim_time / wall) if wall > 0 else float("inf"),
        "stopped": problem,
        "mujoco_warnings": sim.warnings(),
    }


def lasting(path: CartesianPath, duration: float) -> CartesianPath:
    """`path` at the one speed that makes it take `duration` [s] under its profile.

    Constant speed: v = L / T. Trapezoids (each segment from rest to rest): T = L / v + v sum(1 / a_i),
    the smaller root; a duration shorter than 2 sqrt(L sum(1 / a_i)) cannot be reached.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 s, got {duration}")
    if path.accels is None:
        return retime(path, path.length / duration)
    inv_a = float(np.sum(1.0 / path.accels))
    disc = duration**2 - 4.0 * path.length * inv_a
    if disc < 0:
        shortest = 2.0 * math.sqrt(path.length * inv_a)
        raise InputError(
            f"duration {duration:g} s is too short for the path's acceleration: at least {shortest:.3f} s"
        )
    fitted = retime(path, (duration - math.sqrt(disc)) / (2.0 * inv_a))
    if abs(fitted.duration - duration) > 1e-6:  # a segment too short to reach that speed
        raise InputError(
            f"duration {duration:g} s cannot be met with trapezoids on every segment (the shortest "
            f"segments never reach the speed); it would take {fitted.duration:.3f} s"
        )
    return fitted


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
    q_start: Array | None = None,
    **options: Any,
) -> SimLog:
    """Plan `path` at `rate` and simulate it: the defaults are `kr5sim run` with no options (the paper's
    line, analytic `first3`, 25 Hz, its 0.25 m/s, linear interpolation, the default servo).

    Args:
        path: `line`, `circle`, a TOML task file or a `Path`.
        speed: [m/s] replaces the task's speeds; `duration` [s] instead sets the speed that takes that
            long (for a constant profile exactly; a trapezoid adds speed / accel).
        accel: [m/s^2] trapezoidal profile; 0 is the constant speed; None keeps a task file's or
            `Path`'s profile and gives the built-in paths `DEFAULT_ACCEL`.
        q_start: the configuration the arm starts from [rad] (see `planners.plan`).
        options: go to `simulate` (decimation, settle, max_error_mm, speed_tolerance, log_path, progress).
    """
    base = load_path(path) if isinstance(path, str) else path
    if accel is None and isinstance(path, str) and path in BUILTIN:
        accel = DEFAULT_ACCEL
    if duration is not None:
        cartesian = lasting(retime(base, None, accel), duration)
    else:
        cartesian = retime(base, speed, accel)
    samples: Samples = sample(cartesian, rate=rate)
    robot = KR5(tool_offset)
    planned = plan(robot, samples, planner, criterion, q_start)
    return simulate(planned, cartesian, rate, servo, interp, tool_offset, **options)


def summary_text(s: dict[str, Any]) -> str:
    """A short terminal summary of a run."""
    how = f"{s['planner']}" + (f" ({s['criterion']})" if s["criterion"] else "")
    speeds = ", ".join(f"{v:.0f}" for v in s["joint_speed_peak_deg_s"])
    torques = ", ".join(f"{v:.0f}" for v in s["torque_peak_nm"])
    rows = [
        ("run", f"{s['path']} at {s['speed_m_s']:g} m/s ({s['path_duration_s']:.2f} s), {how}"),
        ("control", f"{s['rate_hz']:g} Hz, {s['interp']} interpolation, servo {s['servo']}"),
        (
            "position error [mm]",
            f"max {s['pos_err_max_mm']:.3f}, rms {s['pos_err_rms_mm']:.3f},"
            f" final {s['pos_err_final_mm']:.4f}",
        ),
        (
            "orientation error [deg]",
            f"max {s['ori_err_max_deg']:.3f}, rms {s['ori_err_rms_deg']:.3f},"
            f" final {s['ori_err_final_deg']:.4f}",
        ),
        ("planner's own error [mm]", f"max {s['planner_err_max_mm']:.3g}"),
        ("peak joint speeds [deg/s]", f"{speeds} ({s['joint_speed_peak_ratio']:.2f} x the KR5's maximum)"),
        ("peak torques [N m]", f"{torques} ({s['torque_peak_ratio']:.2f} x the force limits)"),
        ("infeasible plan steps", str(s["infeasible_steps"])),
        (
            "simulated",
            f"{s['sim_time_s']:.2f} s in {s['wall_time_s'] * 1e3:.0f} ms wall, "
            f"{s['realtime_factor']:.0f}x realtime, {s['physics_steps']} steps",
        ),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)
