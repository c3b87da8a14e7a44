"""What a run keeps while it goes: the running figures of its summary (maxima, sums of squares, the last
step), which take the same memory however long the run, and every `decimation`-th step for its log.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.planning import CartesianPath, Plan
from kr5sim.sim.log import FIELD_WIDTHS, LOG_FIELDS, RunSummary, SimLog, first_of_tick
from kr5sim.sim.monitor import saturated_joints
from kr5sim.sim.plant import Plant

Array = NDArray[np.float64]
Setup = tuple[
    float, str, str, str, dict[str, Any]
]  # rate [Hz], servo, interpolation, controller, its options


class Recorder:
    """Chunks of a run's log columns in, the kept log and the run's summary out.

    Args:
        nstep: physics steps the run will take at most; decimation: keep every n-th.
        planner_pos_error: (K,) the position error of each tick's target [m] (the plan's own, or a
            controller's, filled as it answers): logged at the first kept step of each tick (NaN
            elsewhere).
    """

    def __init__(self, nstep: int, decimation: int, planner_pos_error: Array) -> None:
        self.nstep, self.decimation, self.planner_pos_error = nstep, decimation, planner_pos_error
        rows = -(-nstep // decimation)
        self.kept = {
            name: np.empty((rows,) if FIELD_WIDTHS[name] == 1 else (rows, FIELD_WIDTHS[name]))
            for name in LOG_FIELDS
        }
        self.kept["tick"] = np.empty(rows, dtype=np.int_)
        self.rows = 0  # kept so far
        self.steps = 0  # seen so far
        self.last_tick = -1  # the tick of the last kept row
        self.sums = {"pos_err_mm": 0.0, "ori_err_deg": 0.0}  # sums of squares
        self.peaks: dict[str, Any] = {
            "pos_err_mm": 0.0,
            "ori_err_deg": 0.0,
            "qdot": np.zeros(6),
            "force": np.zeros(6),
        }
        self.last: dict[str, float] = {}

    def add(self, columns: dict[str, Array]) -> dict[str, Array]:
        """Take a chunk of consecutive steps (`LOG_FIELDS` but `planner_err_mm`); returns the rows kept."""
        n = len(columns["t"])
        if n == 0:
            return {name: value[:0] for name, value in self.kept.items()}
        for name in ("pos_err_mm", "ori_err_deg"):
            self.sums[name] += float(np.sum(columns[name] ** 2))
            self.peaks[name] = max(self.peaks[name], float(columns[name].max()))
            self.last[name] = float(columns[name][-1])
        for name in ("qdot", "force"):
            self.peaks[name] = np.maximum(self.peaks[name], np.abs(columns[name]).max(axis=0))
        self.last["t"] = float(columns["t"][-1])
        first_kept = (-self.steps) % self.decimation  # the chunk's first row whose step is kept
        self.steps += n
        kept = {name: value[first_kept :: self.decimation] for name, value in columns.items()}  # views
        tick = kept["tick"].astype(np.int_, copy=False)
        first = first_of_tick(tick, self.last_tick)
        kept["planner_err_mm"] = np.where(first, self.planner_pos_error[tick] * 1e3, np.nan)
        m = len(kept["t"])
        for name in LOG_FIELDS:
            self.kept[name][self.rows : self.rows + m] = kept[name]
        self.rows += m
        if m:
            self.last_tick = int(kept["tick"][-1])
        return kept

    def log(self, summary: RunSummary, path: CartesianPath) -> SimLog:
        """The kept rows as a `SimLog`."""
        columns: dict[str, Any] = {name: value[: self.rows] for name, value in self.kept.items()}
        return SimLog(**columns, summary=summary, path=path)

    def summary(
        self, plant: Plant, planned: Plan, path: CartesianPath, setup: Setup, wall: float, problem: str | None
    ) -> RunSummary:
        """Headline numbers of the steps seen: errors, peaks against the KR5's limits, speed of the run
        (`setup`: the control rate [Hz], servo mode, interpolation, controller's name and options)."""
        rate, servo, interp, controller, options = setup
        asked = self.planner_pos_error[np.isfinite(self.planner_pos_error)]
        steps = max(self.steps, 1)
        speed_peak, force_peak = self.peaks["qdot"], self.peaks["force"]
        ratio = force_peak / plant.force_limit
        saturated = saturated_joints(ratio)
        sim_time = self.last.get("t", 0.0) + plant.timestep
        return {
            "pos_err_max_mm": self.peaks["pos_err_mm"],
            "pos_err_rms_mm": float(np.sqrt(self.sums["pos_err_mm"] / steps)),
            "pos_err_final_mm": self.last.get("pos_err_mm", 0.0),
            "ori_err_max_deg": self.peaks["ori_err_deg"],
            "ori_err_rms_deg": float(np.sqrt(self.sums["ori_err_deg"] / steps)),
            "ori_err_final_deg": self.last.get("ori_err_deg", 0.0),
            "planner_err_max_mm": float(asked.max() * 1e3) if asked.size else 0.0,
            "joint_speed_peak_deg_s": np.degrees(speed_peak).tolist(),
            "joint_speed_peak_ratio": float((speed_peak / planned.max_speed).max()),
            "torque_peak_nm": force_peak.tolist(),
            "torque_peak_ratio": float(ratio.max()),
            "torque_limit_nm": plant.force_limit.tolist(),
            "torque_peak_ratio_per_joint": ratio.tolist(),
            "torque_saturated": bool(saturated.size),
            "torque_saturated_joints": saturated.tolist(),
            "infeasible_steps": int((~planned.feasible).sum()),
            "path": path.name,
            "planner": planned.planner,
            "criterion": planned.criterion,
            "controller": controller,
            "controller_options": {key: _plain(value) for key, value in options.items()},
            "rate_hz": rate,
            "interp": interp,
            "servo": servo,
            "speed_m_s": float(path.speeds.max()),
            "path_duration_s": path.duration,
            "timing": "profile" if path.schedule is None else "feasible",
            "requested_duration_s": dataclasses.replace(path, schedule=None).duration,
            "sim_time_s": sim_time,
            "physics_steps": round(sim_time / plant.timestep),
            "logged_steps": self.rows,
            "wall_time_s": wall,
            "realtime_factor": float(sim_time / wall) if wall > 0 else float("inf"),
            "stopped": problem,
            "mujoco_warnings": plant.warnings(),
            "tool_offset_m": planned.tool_offset,
            "tool": None if planned.tool is None else planned.tool.summary(),
            "payload": None if plant.payload is None else plant.payload.summary(),
            "believed_payload": None if plant.believed is None else plant.believed.summary(),
            "plant": plant.options.summary(),
            "decimation": self.decimation,
            "contacts": {"steps": 0, "first": None, "worst": None},  # the runner's ContactWatch fills it
        }


def _plain(value: Any) -> Any:
    """An option's value as JSON takes it: numbers, text, booleans and lists as they are, else its repr."""
    if (
        value is None
        or isinstance(value, bool | int | str)
        or (isinstance(value, float) and math.isfinite(value))
    ):
        return value
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return repr(value)
