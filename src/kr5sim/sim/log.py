"""The log of a simulated run: per physics step, what was commanded, measured and desired, and the
run's summary; written as a set of three files (CSV, NPZ and the summary as JSON).
"""

from __future__ import annotations

import io
import json
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError
from kr5sim.files import atomic_path
from kr5sim.planning import CartesianPath

Array = NDArray[np.float64]

LOG_FIELDS = (
    "t", "tick", "q_cmd", "ctrl", "q", "qdot", "force", "ee_pos", "ee_quat",
    "desired_pos", "desired_quat", "pos_err_mm", "ori_err_deg", "planner_err_mm",
)  # fmt: skip


class RunSummary(TypedDict):
    """A run's headline numbers (`SimLog.summary`, `PATH.json`, `kr5sim run --json`'s `summary`)."""

    pos_err_max_mm: float
    pos_err_rms_mm: float
    pos_err_final_mm: float
    ori_err_max_deg: float
    ori_err_rms_deg: float
    ori_err_final_deg: float
    planner_err_max_mm: float
    joint_speed_peak_deg_s: list[float]
    joint_speed_peak_ratio: float
    torque_peak_nm: list[float]
    torque_peak_ratio: float
    infeasible_steps: int
    path: str
    planner: str
    criterion: str | None
    rate_hz: float
    interp: str
    servo: str
    speed_m_s: float
    path_duration_s: float
    sim_time_s: float
    physics_steps: int
    logged_steps: int
    wall_time_s: float
    realtime_factor: float
    stopped: str | None
    mujoco_warnings: list[str]
    tool_offset_m: float
    decimation: int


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
        summary: JSON-ready headline numbers (`RunSummary`).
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
    summary: RunSummary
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
        columns["planner_err_mm"] = np.where(first_of_tick(kept), per_tick[kept], np.nan)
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


def first_of_tick(tick: NDArray[np.int_]) -> NDArray[np.bool_]:
    first = np.ones(len(tick), dtype=bool)
    first[1:] = tick[1:] != tick[:-1]
    return first


def check_log_target(target: str | Path) -> Path:
    """The base name of a run's log files (PATH.csv, PATH.npz, PATH.json), checked before simulating."""
    text = str(target)
    base = Path(text)
    if base.suffix.lower() in (".csv", ".npz", ".json"):
        base = base.with_suffix("")
    if not text.strip() or not base.name or text.endswith(("/", "\\")) or base.is_dir():
        raise InputError(
            "give a file name without suffix, e.g. renders/run (not a folder)", arg="log_path", value=text
        )
    return base
