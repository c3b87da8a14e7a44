"""What a run keeps while it goes: the running figures of its summary (maxima, sums of squares, the last
step, the joints' margins to their limits over every physics step, and the Jacobian's smallest
singular value at the control ticks and, where it may come near `SIGMA_REFINE`, at every step between
them), which take the same memory however long the run, and every `decimation`-th step for its log,
in a `RowFile` (in memory up to `SPILL_ROWS` rows, beyond that in an unnamed temporary file). The
path-normal deviation (the measured TCP's distance to the nearest point of the desired path) is folded
from the kept rows, in blocks, when the summary is made.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.kinematics import KR5
from kr5sim.planning import SIGMA_REFINE, CartesianPath, Circle, Line, Plan, sigma_floor, smallest_singular
from kr5sim.planning import joint_margins as planning_margins
from kr5sim.sim.log import LOG_FIELDS, RowFile, RunSummary, SimLog, first_of_tick
from kr5sim.sim.monitor import saturated_joints
from kr5sim.sim.plant import Plant

Array = NDArray[np.float64]
SIGMA_ROWS = 4096  # steps whose Jacobians are held at once between two ticks (1.2 MB)
DEV_ROWS = 4096  # kept rows whose distances to the path are computed at once
CHORD_M = 0.002  # [m] a PTP move's TCP curve is taken as a polyline of chords at most this long
CHORDS_MAX = 4096  # chords per PTP move at most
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
        robot: the planner's kinematics (its joint limits and Jacobian), evaluated at the measured
            joint angles: the margins at every step, sigma_min at each tick's first step and, where
            `sigma_floor` of two neighbouring ticks is below `SIGMA_REFINE`, at every step between
            them (None: `KR5()`); folder: where the kept rows spill
            to (None: the system's temporary folder).
    """

    def __init__(
        self,
        nstep: int,
        decimation: int,
        planner_pos_error: Array,
        robot: KR5 | None = None,
        folder: str | None = None,
    ) -> None:
        self.nstep, self.decimation, self.planner_pos_error = nstep, decimation, planner_pos_error
        self.robot = KR5() if robot is None else robot
        self.kept = RowFile(-(-nstep // decimation), folder)
        self.steps = 0  # seen so far
        self.last_tick = -1  # the tick of the last kept row
        self.tick_seen = -1  # the tick of the last step seen
        self.margin = np.full(6, np.inf)  # [rad] each joint's smallest distance to its nearer limit
        self.margin_t = np.zeros(6)  # [s] when
        self.margin_lower = np.ones(6, dtype=bool)  # the nearer limit was the lower one
        self.sigma = (math.inf, 0.0)  # the smallest singular value of the Jacobian, when [s]
        self.tail_t, self.tail_q = np.empty(0), np.empty((0, 6))  # the steps from the last tick's first
        self.sums = {"pos_err_mm": 0.0, "ori_err_deg": 0.0}  # sums of squares
        self.peaks: dict[str, Any] = {
            "pos_err_mm": 0.0,
            "ori_err_deg": 0.0,
            "qdot": np.zeros(6),
            "force": np.zeros(6),
        }
        self.last: dict[str, float] = {}

    @property
    def rows(self) -> int:
        """The rows kept so far."""
        return self.kept.rows

    def close(self) -> None:
        """Close the row file (a log made by `log` keeps its rows)."""
        self.kept.close()

    def add(self, columns: dict[str, Array]) -> dict[str, Array]:
        """Take a chunk of consecutive steps (`LOG_FIELDS` but `planner_err_mm`); returns the rows kept."""
        n = len(columns["t"])
        if n == 0:
            return self.kept.read(LOG_FIELDS, 0, 0)
        tick_all = columns["tick"].astype(np.int_, copy=False)
        at_tick = first_of_tick(tick_all, self.tick_seen)
        self.tick_seen = int(tick_all[-1])
        self._margins(columns["t"], columns["q"])
        self._sigma(columns["t"], columns["q"], at_tick)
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
        self.kept.append(kept)
        if len(kept["t"]):
            self.last_tick = int(kept["tick"][-1])
        return kept

    def _margins(self, t: Array, q: Array) -> None:
        """Fold the measured joint angles q (n, 6) [rad] at steps t (n,) [s] into the joints' margins to
        their limits (the first smallest kept)."""
        margin = joint_margins(self.robot, q)
        k, joints = np.argmin(margin, axis=0), np.arange(6)
        smaller = margin[k, joints] < self.margin
        self.margin = np.where(smaller, margin[k, joints], self.margin)
        self.margin_t = np.where(smaller, t[k], self.margin_t)
        lo, hi = self.robot.joint_limits[:, 0], self.robot.joint_limits[:, 1]
        at_lower = q[k, joints] - lo <= hi - q[k, joints]
        self.margin_lower = np.where(smaller, at_lower, self.margin_lower)

    def _sigma(self, t: Array, q: Array, at_tick: NDArray[np.bool_], last: bool = False) -> None:
        """Fold sigma_min at the steps t (n,) [s], q (n, 6) [rad] (`at_tick`: a tick's first step) into
        the smallest: at each tick, and at every step between two ticks whose `sigma_floor` (from the
        joints' travel between them) is below `SIGMA_REFINE`. The steps from the last tick on wait for
        the next chunk (its next tick), or, `last`, are checked against the last tick alone; more than
        `SIGMA_ROWS` of them (a settle, which has no ticks) are checked so at once, their last step
        taken as a tick, so that memory does not grow with the settle time."""
        held = np.zeros(len(self.tail_t), dtype=bool)
        held[:1] = True  # the tail starts at a tick's first step
        t, q, at_tick = (
            np.concatenate([self.tail_t, t]),
            np.concatenate([self.tail_q, q]),
            np.concatenate([held, at_tick]),
        )
        if not len(t):
            return
        at_tick[0] = True  # steps before any tick (none in a run) are taken as from one
        starts = np.flatnonzero(at_tick)
        sigma = sigma_min(self.robot, q[starts])
        self._fold(sigma, t[starts])
        travel = np.concatenate([np.zeros((1, 6)), np.cumsum(np.abs(np.diff(q, axis=0)), axis=0)])
        stop, a, b = starts[1:], sigma[:-1], sigma[1:]  # the stretches between ticks: rows start+1:stop
        moved = travel[starts[1:]] - travel[starts[:-1]]  # (stretches, 6) each joint's path length
        if (
            last
        ):  # the steps after the last tick, no tick at their end: sigma_floor(a, a, 2 dq) = a - slopes . dq
            stop, a, b = np.append(stop, len(t)), np.append(a, sigma[-1]), np.append(b, sigma[-1])
            moved = np.vstack([moved, 2 * (travel[-1] - travel[starts[-1]])])
        refine = sigma_floor(self.robot, a, b, moved) < SIGMA_REFINE
        mark = np.zeros(len(t) + 1, dtype=np.int_)  # +1 where a refined stretch starts, -1 past its end
        np.add.at(mark, starts[: len(stop)][refine] + 1, 1)
        np.add.at(mark, stop[refine], -1)
        rows = np.flatnonzero(np.cumsum(mark)[: len(t)] > 0)
        for first in range(0, len(rows), SIGMA_ROWS):
            part = rows[first : first + SIGMA_ROWS]
            self._fold(sigma_min(self.robot, q[part]), t[part])
        keep = len(t) if last else starts[-1]
        self.tail_t, self.tail_q = t[keep:], q[keep:]
        if len(self.tail_t) > SIGMA_ROWS:  # a long stretch with no tick (a settle): checked as it goes
            tail_t, tail_q = self.tail_t, self.tail_q
            self.tail_t, self.tail_q = np.empty(0), np.empty((0, 6))
            self._sigma(tail_t[:-1], tail_q[:-1], np.zeros(len(tail_t) - 1, dtype=bool), last=True)
            self.tail_t, self.tail_q = tail_t[-1:], tail_q[-1:]  # its last step starts the next stretch

    def end(self) -> None:
        """The run is over: fold sigma_min at the steps after its last tick (`summary` does it)."""
        self._sigma(np.empty(0), np.empty((0, 6)), np.empty(0, dtype=bool), last=True)

    def _fold(self, sigma: Array, t: Array) -> None:
        """Keep the smallest of sigma (n,) at t (n,) [s] if it is below the smallest so far."""
        if len(sigma):
            j = int(np.argmin(sigma))
            if sigma[j] < self.sigma[0]:
                self.sigma = (float(sigma[j]), float(t[j]))

    def _path_deviation(self, path: CartesianPath) -> tuple[float, float]:
        """The kept rows' path-normal deviation: max and rms [mm] of `path_distance` (0, 0 if none)."""
        peak, squares, shapes = 0.0, 0.0, path_shapes(path)
        for start in range(0, self.rows, DEV_ROWS):
            rows = self.kept.read(("ee_pos", "desired_pos"), start, start + DEV_ROWS)
            at_time = np.linalg.norm(rows["ee_pos"] - rows["desired_pos"], axis=1)  # a point of the path
            dist = path_distance(path, rows["ee_pos"], at_time, shapes) * 1e3
            peak, squares = max(peak, float(dist.max())), squares + float(np.sum(dist**2))
        return peak, math.sqrt(squares / self.rows) if self.rows else 0.0

    def log(self, summary: RunSummary, path: CartesianPath) -> SimLog:
        """The kept rows as a `SimLog` (its arrays are the row file's: `RowFile.arrays`)."""
        columns: dict[str, Any] = self.kept.arrays()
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
        self.end()
        dev_max, dev_rms = self._path_deviation(path)
        if not np.isfinite(self.margin).all():  # no step seen: the plan's start
            self._margins(np.zeros(1), planned.q[:1])
            self._sigma(np.zeros(1), planned.q[:1], np.ones(1, dtype=bool), last=True)
        return {
            "pos_err_max_mm": self.peaks["pos_err_mm"],
            "pos_err_rms_mm": float(np.sqrt(self.sums["pos_err_mm"] / steps)),
            "pos_err_final_mm": self.last.get("pos_err_mm", 0.0),
            "path_dev_max_mm": dev_max,
            "path_dev_rms_mm": dev_rms,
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
            "joint_margin_deg": np.degrees(self.margin).tolist(),
            "joint_margin_t_s": self.margin_t.tolist(),
            "joint_margin_side": ["lower" if lower else "upper" for lower in self.margin_lower],
            "sigma_min": self.sigma[0],
            "sigma_min_t_s": self.sigma[1],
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
            "speed_peak_m_s": path.peak_speed,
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


Shape = tuple[Circle | None, Array, Array, float]  # an arc or None (a polyline), its vertices, centre, radius


def path_shapes(path: CartesianPath) -> list[Shape]:
    """Each segment's positions as a shape: a circular arc (with its ends) or a polyline (a line's two
    ends; a PTP move's TCP curve as chords of at most `CHORD_M`), with a sphere that holds it."""
    shapes: list[Shape] = []
    for segment in path.segments:
        if isinstance(segment, Circle):
            vertices = np.stack([segment.start[:3, 3], segment.end[:3, 3]])
            shapes.append((segment, vertices, segment.center, segment.radius))
            continue
        if isinstance(segment, Line):
            vertices = np.stack([segment.start[:3, 3], segment.end[:3, 3]])
        else:
            vertices = _ptp_polyline(segment)
        centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
        shapes.append((None, vertices, centre, float(np.linalg.norm(vertices - centre, axis=1).max())))
    return shapes


def path_distance(
    path: CartesianPath, points: Array, upper: Array | None = None, shapes: list[Shape] | None = None
) -> Array:
    """The distance (n,) [m] from each point (n, 3) [m] to the nearest point of the path's positions:
    exact on lines and circular arcs, on a PTP move to its TCP curve as chords of at most `CHORD_M`.
    `upper` (n,) [m]: a distance to some point of the path (the time-based error), which lets the
    segments whose holding sphere is further away be skipped; `shapes`: `path_shapes(path)`, if made."""
    best = np.full(len(points), np.inf) if upper is None else np.array(upper, dtype=np.float64)
    for arc, vertices, centre, radius in path_shapes(path) if shapes is None else shapes:
        near = np.flatnonzero(np.linalg.norm(points - centre, axis=1) - radius < best)
        if not len(near):
            continue
        part = points[near]
        dist = _arc_distance(arc, part) if arc is not None else _chords_distance(vertices, part)
        best[near] = np.minimum(best[near], dist)
    return best


def _arc_distance(arc: Circle, points: Array) -> Array:
    """The distance (n,) [m] from points (n, 3) to a circular arc: its circle's where the point's angle
    about the axis lies on the arc, else the nearer end's (the distance grows with the angle away)."""
    offset = points - arc.center
    height = offset @ arc.normal
    inplane = offset - height[:, None] * arc.normal
    across = np.linalg.norm(inplane, axis=1)
    angle = np.arctan2(inplane @ arc._v, inplane @ arc._u) * np.sign(arc.sweep) % (2 * np.pi)
    on_arc = (abs(arc.sweep) >= 2 * np.pi) | (angle <= abs(arc.sweep))
    to_circle = np.hypot(height, across - arc.radius)
    ends = np.stack([arc.start[:3, 3], arc.end[:3, 3]])
    to_ends = np.linalg.norm(points[:, None, :] - ends[None], axis=2).min(axis=1)
    out: Array = np.where(on_arc, to_circle, to_ends)
    return out


def _ptp_polyline(segment: Any) -> Array:
    """A PTP move's TCP positions (m, 3) [m] at times dense enough for chords of at most `CHORD_M`."""
    coarse, _, _ = segment.evaluate(np.linspace(0.0, segment.length, 65))
    travel = float(np.linalg.norm(np.diff(coarse[:, :3, 3], axis=0), axis=1).sum())
    count = int(min(CHORDS_MAX, max(64, math.ceil(2 * travel / CHORD_M))))
    poses, _, _ = segment.evaluate(np.linspace(0.0, segment.length, count + 1))
    positions: Array = poses[:, :3, 3]
    return positions


def _chords_distance(vertices: Array, points: Array) -> Array:
    """The distance (n,) [m] from points (n, 3) to a polyline through vertices (m, 3), m >= 2, in blocks
    of points so that at most about 2e6 point-chord pairs are held at once."""
    a, d = vertices[:-1], np.diff(vertices, axis=0)
    length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    out = np.empty(len(points))
    block = max(1, 2_000_000 // len(a))
    for first in range(0, len(points), block):
        p = points[first : first + block, None, :] - a[None]  # (b, m - 1, 3)
        u = np.clip(np.einsum("bij,ij->bi", p, d) / length2, 0.0, 1.0)
        gap = p - u[..., None] * d[None]
        out[first : first + block] = np.sqrt(np.einsum("bij,bij->bi", gap, gap).min(axis=1))
    return out


def joint_margins(robot: KR5, q: Array) -> Array:
    """Each joint's distance to its nearer limit (n, 6) [rad] at joint angles q (n, 6) (the planner's
    `joint_margins` with the robot's limits)."""
    return planning_margins(q, robot.joint_limits)


def sigma_min(robot: KR5, q: Array) -> Array:
    """The smallest singular value (n,) of the 6x6 geometric Jacobian at q (n, 6) (`smallest_singular`)."""
    return smallest_singular(robot, q)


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
