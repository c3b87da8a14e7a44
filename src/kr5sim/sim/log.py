"""The log of a simulated run: per physics step, what was commanded, measured and desired, and the
run's summary; written as a set of three files (CSV, NPZ and the summary as JSON).

A run keeps its rows in a `RowFile`: up to `SPILL_ROWS` in memory, more in an unnamed temporary file
that the log's arrays map, so memory grows only with the rows a caller reads, and the file is gone
when the log is.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError
from kr5sim.files import StagedSet, check_folder, naming
from kr5sim.geometry import make_pose, pose_to_kuka, quat_to_matrix, theta_to_kuka_axes
from kr5sim.planning import CartesianPath

Array = NDArray[np.float64]

LOG_FIELDS = (
    "t",
    "tick",
    "q_cmd",
    "ctrl",
    "q",
    "qdot",
    "force",
    "ee_pos",
    "ee_quat",
    "desired_pos",
    "desired_quat",
    "pos_err_mm",
    "ori_err_deg",
    "planner_err_mm",
    "contacts",
    "contact_depth_mm",
    "contact_force_n",
)
"""The log's columns, in the order of its files (`SimLog`'s arrays)."""


class _RunSummary(TypedDict):
    """A run's headline numbers (`SimLog.summary`, `PATH.json`, `kr5sim run --json`'s `summary`)."""

    pos_err_max_mm: float
    pos_err_rms_mm: float
    pos_err_final_mm: float
    # the distance from the measured TCP to the nearest point of the desired path (not the point at the
    # same time: no lag along the path), at every logged step (ISO 9283's path deviation):
    path_dev_max_mm: float
    path_dev_rms_mm: float
    ori_err_max_deg: float
    ori_err_rms_deg: float
    ori_err_final_deg: float
    planner_err_max_mm: float
    joint_speed_peak_deg_s: list[float]
    joint_speed_peak_ratio: float
    torque_peak_nm: list[float]
    torque_peak_ratio: float
    torque_limit_nm: list[float]
    torque_peak_ratio_per_joint: list[float]
    torque_saturated: bool
    torque_saturated_joints: list[int]
    # measured on the planner's kinematics: the margins at every physics step, sigma_min at each control
    # tick's first step and, where it may come below `SIGMA_REFINE` (0.2), at every step between ticks:
    joint_margin_deg: list[float]  # (6,) each joint's smallest distance to its nearer limit; < 0 outside
    joint_margin_t_s: list[float]  # (6,) when [s]
    joint_margin_side: list[str]  # (6,) which limit was the nearer then: "lower" or "upper"
    sigma_min: float  # the smallest singular value of the 6x6 geometric Jacobian
    sigma_min_t_s: float  # when [s]
    infeasible_steps: int
    path: str
    planner: str
    criterion: str | None
    controller: str  # `precomputed` (the plan's targets) or the controller in the loop
    controller_options: dict[str, Any]  # its keyword options (the analytic one's criterion included)
    rate_hz: float
    interp: str
    servo: str
    speed_m_s: float  # the speed the path asks for (its fastest segment's)
    speed_peak_m_s: float | None  # the fastest its lines and circles reach (ramps too short: less)
    path_duration_s: float
    timing: str  # "profile" (the path's own speed profile) or "feasible" (re-timed within the limits)
    requested_duration_s: float  # [s] the duration the path's own profile asks for
    sim_time_s: float
    physics_steps: int
    logged_steps: int
    wall_time_s: float
    realtime_factor: float
    stopped: str | None
    mujoco_warnings: list[str]
    tool_offset_m: float
    tool: dict[str, Any] | None  # `Tool.summary()`: name, b6_m, frame6, flange
    payload: dict[str, Any] | None  # `Payload.summary()`: name, mass_kg, com_mm, inertia_kg_m2
    believed_payload: dict[str, Any] | None  # what the controller's model carries
    plant: dict[str, Any]  # `PlantOptions.summary()`: how the simulated arm differs from the model
    decimation: int
    # steps in contact, the first and the worst contact: {"t_s", "pair", "depth_mm", "force_n"}
    contacts: dict[str, Any]


class RunSummary(_RunSummary, total=False):
    """A run's headline numbers, and `config`: what the run was asked (`RunConfig.summary()`), for a
    run made from a config (`kr5sim.run`, `kr5sim run`)."""

    config: dict[str, Any]


@dataclass(frozen=True)
class SimLog:
    """Per logged physics step (M of them), SI units unless named otherwise.

    Attributes:
        t: (M,) time [s].
        tick: (M,) the control tick in force.
        q_cmd: (M, 6) the position command [rad].
        ctrl: (M, 6) the servo input (with feed-forward) [rad].
        q: (M, 6) measured joint angles [rad].
        qdot: (M, 6) measured joint speeds [rad/s].
        force: (M, 6) actuator forces [N m].
        ee_pos: (M, 3) the `ee` site's position, from MuJoCo's sensors [m].
        ee_quat: (M, 4) its orientation (w, x, y, z).
        desired_pos: (M, 3) the path's position at t [m].
        desired_quat: (M, 4) the path's orientation at t (w, x, y, z).
        pos_err_mm: (M,) end-effector position error [mm].
        ori_err_deg: (M,) end-effector orientation error [deg].
        planner_err_mm: (M,) the planner's own kinematic error at its tick's first step, else NaN [mm].
        contacts: (M,) the step's contacts (floor, obstacles, the arm itself); 0 where the plan's
            clearance left nothing to touch (`kr5sim.sim.clearance`).
        contact_depth_mm: (M,) the deepest penetration [mm].
        contact_force_n: (M,) the largest normal force [N].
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
    contacts: Array
    contact_depth_mm: Array
    contact_force_n: Array
    summary: RunSummary
    path: CartesianPath | None = None  # the path simulated (for rendering); not written to files

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self) -> dict[str, Array]:
        """The logged columns by name."""
        return {name: getattr(self, name) for name in LOG_FIELDS}

    def write(self, target: str | Path, kuka: bool = False) -> list[Path]:
        """Write `<target>.csv`, `<target>.npz` and `<target>.json` (the summary) as one set (see
        `LogFiles`, and for `kuka` its KUKA columns); a suffix .csv, .npz or .json on `target` is
        dropped first.

        Args:
            target: the files' base name
            kuka: add KUKA's columns (axis values [deg], X, Y, Z, A, B, C [mm, deg])

        Returns:
            The files written.
        """
        with LogFiles(target, kuka) as files:
            for start in range(0, len(self), CHUNK_ROWS):
                files.append(self.read(LOG_FIELDS, start, start + CHUNK_ROWS))
            return files.finish(self)

    def read(self, names: Sequence[str], start: int, stop: int) -> dict[str, NDArray[Any]]:
        """Rows start:stop of the columns `names` (a `Reader`).

        Args:
            names: column names (`LOG_FIELDS`)
            start: the first row
            stop: the row after the last
        """
        return {name: getattr(self, name)[start:stop] for name in names}


Reader = Callable[[Sequence[str], int, int], dict[str, NDArray[Any]]]  # columns, rows start:stop
CHUNK_ROWS = 65536  # rows written to the log files at a time
DTYPES = {name: np.dtype(np.int_ if name == "tick" else np.float64) for name in LOG_FIELDS}


class RowFile:
    """Up to `capacity` log rows: the first `SPILL_ROWS` in memory, and once there are more, all of
    them in an unnamed temporary file in `folder` (None: the system's, `tempfile.gettempdir()`), each
    column in its own region; memory stays that of `SPILL_ROWS` rows however many are kept.

    `arrays` gives the rows kept: in-memory arrays, or (after a spill) copy-on-write arrays mapping the
    file, which take memory only where read; the file's space is freed when the last of them and the
    `RowFile` are gone (also if the process is killed). A write that fails (a full disk) names the
    folder.
    """

    def __init__(self, capacity: int, folder: str | Path | None = None) -> None:
        self.folder = Path(tempfile.gettempdir() if folder is None else folder)
        self.capacity, self.rows, self.flushed = capacity, 0, 0  # kept, and of them in the file
        size = min(capacity, SPILL_ROWS)
        self.buffer = {name: np.empty(_shape(name, size), dtype=DTYPES[name]) for name in LOG_FIELDS}
        self.file: IO[bytes] | None = None
        self.offset: dict[str, int] = {}
        end = 0
        for name in LOG_FIELDS:
            self.offset[name] = end
            end += capacity * FIELD_WIDTHS[name] * 8

    def __enter__(self) -> RowFile:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Close the file, if any (arrays made by `arrays` keep their rows)."""
        if self.file is not None:
            self.file.close()
            self.file = None

    def append(self, columns: dict[str, NDArray[Any]]) -> None:
        """Rows of every column of `LOG_FIELDS` (each (m, ...)), after those kept."""
        m = len(columns["t"])
        if self.rows + m > self.capacity:
            raise ValueError(f"{self.rows + m} rows do not fit in a row file of {self.capacity}")
        done = 0
        while done < m:
            held = self.rows - self.flushed
            if held == len(self.buffer["t"]):
                self._flush()
                held = 0
            n = min(m - done, len(self.buffer["t"]) - held)
            for name in LOG_FIELDS:
                self.buffer[name][held : held + n] = columns[name][done : done + n]
            self.rows, done = self.rows + n, done + n

    def _flush(self) -> None:
        """Write the buffered rows to the file (made at the first flush)."""
        with naming(self.folder / "kr5sim's temporary log rows"):
            if self.file is None:
                self.file = tempfile.TemporaryFile(dir=self.folder)
            held = self.rows - self.flushed
            for name in LOG_FIELDS:
                at = self.offset[name] + self.flushed * FIELD_WIDTHS[name] * 8
                os.pwrite(self.file.fileno(), self.buffer[name][:held].tobytes(), at)
        self.flushed = self.rows

    def read(self, names: Sequence[str], start: int, stop: int) -> dict[str, NDArray[Any]]:
        """Rows start:stop (within those kept) of the columns `names`, as new arrays (a `Reader`)."""
        start, stop = max(0, start), min(stop, self.rows)
        out = {}
        for name in names:
            width, parts = FIELD_WIDTHS[name], []
            if start < self.flushed and self.file is not None:
                n = min(stop, self.flushed) - start
                raw = os.pread(self.file.fileno(), n * width * 8, self.offset[name] + start * width * 8)
                parts.append(np.frombuffer(raw, dtype=DTYPES[name]).reshape(_shape(name, n)))
            held = self.buffer[name][max(start, self.flushed) - self.flushed : max(stop - self.flushed, 0)]
            out[name] = np.concatenate([*parts, held]) if parts else held.copy()
        return out

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The rows kept: the buffer's (no spill), else arrays mapping the file (copy-on-write:
        writing to one changes neither the file nor the others)."""
        if self.file is None:
            return {name: value[: self.rows] for name, value in self.buffer.items()}
        self._flush()
        out = {}
        for name in LOG_FIELDS:
            mapped = np.memmap(self.file, DTYPES[name], "c", self.offset[name], _shape(name, self.rows))
            out[name] = mapped.view(np.ndarray)  # a plain array; the mapping lives as its base
        return out


SPILL_ROWS = 16384  # rows a `RowFile` holds in memory (6.8 MB); more go to its temporary file


def _shape(name: str, rows: int) -> tuple[int, ...]:
    """The shape of `rows` rows of the log column `name`."""
    width = FIELD_WIDTHS[name]
    return (rows,) if width == 1 else (rows, width)


LOG_SUFFIXES = (".csv", ".npz", ".json")


def log_files(base: Path) -> list[Path]:
    """PATH.csv, PATH.npz and PATH.json of a log's base name."""
    return [base.with_name(base.name + suffix) for suffix in LOG_SUFFIXES]


def csv_header(kuka: bool = False) -> str:
    """The CSV's column names: scalars by name, vectors as name0, name1, ...; then `KUKA_COLUMNS`."""
    names = []
    for name in LOG_FIELDS:
        width = FIELD_WIDTHS[name]
        names += [name] if width == 1 else [f"{name}{i}" for i in range(width)]
    return ",".join(names + list(KUKA_COLUMNS if kuka else ()))


# The KUKA view of each logged step, after the SI columns: the measured joints as axis values A1..A6
# [deg] and the measured TCP (the `ee` site) as X, Y, Z [mm], A, B, C [deg] in the base frame.
KUKA_COLUMNS = (
    *(f"kuka_A{i}_deg" for i in range(1, 7)),
    "kuka_X_mm",
    "kuka_Y_mm",
    "kuka_Z_mm",
    "kuka_A_deg",
    "kuka_B_deg",
    "kuka_C_deg",
)


def kuka_columns(columns: dict[str, Array]) -> tuple[Array, Array]:
    """Axis values A1..A6 (n, 6) [deg] of the logged `q`, and the KUKA pose [X, Y, Z, A, B, C] (n, 6)
    [mm, deg] of the logged `ee_pos`, `ee_quat`."""
    q = np.asarray(columns["q"], dtype=np.float64).reshape(-1, 6)
    pos = np.asarray(columns["ee_pos"], dtype=np.float64).reshape(-1, 3)
    quat = np.asarray(columns["ee_quat"], dtype=np.float64).reshape(-1, 4)
    if not len(q):
        return np.empty((0, 6)), np.empty((0, 6))
    return theta_to_kuka_axes(q), pose_to_kuka(make_pose(pos, quat_to_matrix(quat)))


FIELD_WIDTHS = {
    "t": 1,
    "tick": 1,
    "q_cmd": 6,
    "ctrl": 6,
    "q": 6,
    "qdot": 6,
    "force": 6,
    "ee_pos": 3,
    "ee_quat": 4,
    "desired_pos": 3,
    "desired_quat": 4,
    "pos_err_mm": 1,
    "ori_err_deg": 1,
    "planner_err_mm": 1,
    "contacts": 1,
    "contact_depth_mm": 1,
    "contact_force_n": 1,
}
ROW_BYTES = 8 * sum(FIELD_WIDTHS.values())  # one logged step in the `RowFile`


class LogFiles:
    """A run's log files, written as the run goes: CSV rows are streamed chunk by chunk into a
    temporary file; `finish` adds the NPZ and the summary and renames the three into place as a set.

    A run that stopped early is written as PATH.failed.csv, .npz, .json, beside (never over) a good
    log. Leaving the context without `finish` (an error, an interrupt) leaves no file behind. With
    `kuka`, the CSV has `KUKA_COLUMNS` after the others and the NPZ `kuka_axes_deg`, `kuka_pose_mm_deg`.
    """

    def __init__(self, target: str | Path, kuka: bool = False) -> None:
        self.base = check_log_target(target)
        self.kuka = bool(kuka)
        self.staged = StagedSet(log_files(self.base))
        self.csv = self.staged.temps[0].open("w", encoding="utf-8")
        self.csv.write(csv_header(self.kuka) + "\n")

    def __enter__(self) -> LogFiles:
        return self

    def __exit__(self, *exc: Any) -> None:
        with contextlib.suppress(OSError):  # the write that failed is reported already
            self.csv.close()
        self.staged.__exit__(*exc)

    def append(self, columns: dict[str, Array]) -> None:
        """Rows of the log columns (`LOG_FIELDS`, each (n, ...)); NaN (no planner error) as nan."""
        n = len(columns["t"])
        if not n:
            return
        with naming(self.staged.targets[0]):
            parts = [np.asarray(columns[name], dtype=np.float64).reshape(n, -1) for name in LOG_FIELDS]
            table = np.hstack(parts + list(kuka_columns(columns) if self.kuka else ()))
            np.savetxt(self.csv, table, fmt="%.17g", delimiter=",")
            self.csv.flush()

    def finish(self, log: SimLog, read: Reader | None = None) -> list[Path]:
        """Write the NPZ (its columns from `read`, default the log's own arrays, a chunk of rows at a
        time) and the summary, then rename the set into place; returns the files."""
        with naming(self.staged.targets[0]):
            self.csv.close()
        npz, summary = self.staged.temps[1], self.staged.temps[2]
        with naming(self.staged.targets[1]), npz.open("wb") as fh:
            write_npz(fh, len(log), log.read if read is None else read, log.summary, self.kuka)
        with naming(self.staged.targets[2]):
            summary.write_text(json.dumps(log.summary, indent=2) + "\n", encoding="utf-8")
        failed = log.summary["stopped"] is not None
        return self.staged.commit(targets=log_files(failed_base(self.base)) if failed else None)


def write_npz(fh: IO[bytes], rows: int, read: Reader, summary: RunSummary, kuka: bool = False) -> None:
    """The log's NPZ (as `np.savez` writes it: `LOG_FIELDS`, `summary` as JSON text and, with `kuka`,
    `kuka_axes_deg`, `kuka_pose_mm_deg`), its `rows` read `CHUNK_ROWS` at a time."""

    names = LOG_FIELDS + (KUKA_NPZ if kuka else ())
    with zipfile.ZipFile(fh, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
        for name in names:
            dtype, width = DTYPES.get(name, np.dtype(np.float64)), FIELD_WIDTHS.get(name, 6)
            with zf.open(f"{name}.npy", "w", force_zip64=True) as out:
                header = {
                    "descr": np.lib.format.dtype_to_descr(dtype),
                    "fortran_order": False,
                    "shape": (rows,) if width == 1 else (rows, width),
                }
                np.lib.format.write_array_header_1_0(out, header)
                for start in range(0, rows, CHUNK_ROWS):
                    part = _npz_column(read, name, start, start + CHUNK_ROWS)
                    out.write(np.ascontiguousarray(part, dtype=dtype).tobytes())
            if name == LOG_FIELDS[-1]:
                with zf.open("summary.npy", "w", force_zip64=True) as out:
                    np.lib.format.write_array(out, np.array(json.dumps(summary)), allow_pickle=False)


KUKA_NPZ = ("kuka_axes_deg", "kuka_pose_mm_deg")  # the NPZ's KUKA columns (`kuka_columns`)


def _npz_column(read: Reader, name: str, start: int, stop: int) -> NDArray[Any]:
    """Rows start:stop of an NPZ column: a logged one, or one of `KUKA_NPZ` made from q and the pose."""
    if name in KUKA_NPZ:
        return kuka_columns(read(("q", "ee_pos", "ee_quat"), start, stop))[KUKA_NPZ.index(name)]
    return read((name,), start, stop)[name]


def failed_base(base: Path) -> Path:
    """Where a run that stopped early leaves its log: PATH.failed (never over a good PATH.*)."""
    return base.with_name(base.name + ".failed")


def first_of_tick(tick: NDArray[np.int_], previous: int = -1) -> NDArray[np.bool_]:
    """True where a row's tick differs from the row before (`previous`: the tick before the first)."""
    first = np.ones(len(tick), dtype=bool)
    if len(tick):
        first[0] = tick[0] != previous
        first[1:] = tick[1:] != tick[:-1]
    return first


def check_log_target(target: str | Path) -> Path:
    """The base name of a run's log files (PATH.csv, PATH.npz, PATH.json), checked before simulating.

    Args:
        target: the base name (a suffix .csv, .npz or .json is dropped)

    Raises:
        InputError: not a file name, a folder, or a folder that cannot be written.
    """
    if not isinstance(target, str | os.PathLike):
        raise InputError(f"must be a file name, got {target!r}", arg="log_path")
    text = str(target)
    base = Path(text)
    if base.suffix.lower() in (".csv", ".npz", ".json"):
        base = base.with_suffix("")
    if not text.strip() or not base.name or text.endswith(("/", "\\")) or base.is_dir():
        raise InputError(
            "give a file name without suffix, e.g. renders/run (not a folder)", arg="log_path", value=text
        )
    check_folder(base, "log_path")
    for path in log_files(base) + log_files(failed_base(base)):
        check_folder(path, "log_path")
    return base
