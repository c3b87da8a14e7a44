"""A KRL program as kr5sim's task: `load` runs the program's statements (`interpreter`) and turns the
motions it commands into the `CartesianPath` a task file with the same moves gives (PTP moves with
joint targets or poses, lines, circles; WAIT SEC as a hold), with the program's tool and load.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError, Kr5simError, PlanningError, UnreachableError
from kr5sim.geometry import (
    kuka_axes_to_theta,
    kuka_to_pose,
    make_pose,
    matrix_to_abc,
    matrix_to_rotvec,
    pose_to_kuka,
    rotvec_to_matrix,
    theta_to_kuka_axes,
)
from kr5sim.kinematics import KR5, Tool, get_tool, ik_status
from kr5sim.krl.interpreter import Interpreter, Motion, Source
from kr5sim.krl.parse import parse, read_text
from kr5sim.planning import PTP, CartesianPath, JointTrajectory, parse_task

Array = NDArray[np.float64]

SAME_POSITION_M = (
    1e-9  # [m] a LIN/CIRC/PTP target this close to where the arm is (and turned alike) moves nothing
)
HOLD_FOLLOW_SAMPLES = 200  # samples along a line or circle when carrying the configuration to a WAIT


@dataclass(frozen=True)
class Program:
    """A KRL program as kr5sim's task.

    Attributes:
        path: the `CartesianPath` of its motions (the first motion's target is where it starts: the
            KR C's BCO run is not simulated), with the program's load as its `payload`.
        tool: the program's TCP ($TOOL at its first motion) as a kr5sim `Tool`.
        payload: $LOAD at the first motion as {"mass_kg", "com_mm", "inertia_kg_m2"}, or None.
        lines: the KRL line of each of the path's segments.
        statements: the KRL statement of each segment (its source line).
        q_start: (6,) the configuration [rad] it starts in (give it to `RunConfig.q_start`).
        source: the .src file.
        notes: the warnings said while it was read.
    """

    path: CartesianPath
    tool: Tool
    payload: dict[str, Any] | None
    lines: tuple[int, ...]
    statements: tuple[str, ...]
    q_start: Array
    source: Path
    notes: tuple[str, ...] = ()

    def run_fields(self) -> dict[str, Any]:
        """The `kr5sim.RunConfig` fields that run this program: `RunConfig(**program.run_fields(),
        rate=50)` (its load comes with the path: `payload="task"`, the default)."""
        return {"path": self.path, "tool": self.tool, "q_start": tuple(float(q) for q in self.q_start)}

    def where(self, segment: int) -> str:
        """'PROG.src line N (STATEMENT)' of path segment `segment`.

        Args:
            segment: the path segment's index
        """
        return f"{self.source} line {self.lines[segment]} ({self.statements[segment]!r})"

    def segment_near(self, pose: Any) -> int:
        """The segment whose path passes nearest `pose`'s position (4, 4) [m].

        Args:
            pose: a pose (4, 4) [m]
        """
        target = np.asarray(pose, dtype=np.float64)[:3, 3]
        best, best_d = 0, np.inf
        for k, seg in enumerate(self.path.segments):
            s = np.linspace(0.0, seg.length, 101)
            d = float(np.min(np.linalg.norm(seg.evaluate(s)[0][:, :3, 3] - target, axis=-1)))
            if d < best_d:
                best, best_d = k, d
        return best

    def segment_at(self, t: float, timed: CartesianPath | None = None) -> int:
        """The segment the arm is on at time t [s] of `timed` (this path as a run retimed it; default
        the path itself).

        Args:
            t: the time [s]
            timed: the path as the run timed it; None: `path`
        """
        ends = np.cumsum((timed or self.path).durations)
        return min(int(np.searchsorted(ends, t, side="left")), len(ends) - 1)

    def explain(self, exc: Kr5simError) -> Kr5simError:
        """The error `exc` (an unreachable sample, a limit, a collision) naming the KRL line it came
        from, where its pose says.

        Args:
            exc: the error a plan or run raised
        """
        pose = getattr(exc, "pose", None)
        if pose is None or len(self.path.segments) == 0:
            return exc
        where = self.where(self.segment_near(pose))
        if isinstance(exc, UnreachableError):
            return UnreachableError(f"{where}: {exc.reason}", exc.index, exc.pose, exc.pose_text)
        return InputError(f"{where}: {exc}")


def configuration(
    robot: KR5, pose: Array, status: int | None, turn: int | None, q_ref: Array | None
) -> Array:
    """The configuration [rad] a PTP to `pose` (4, 4) [m] with an E6POS's S and T moves to: the branch
    S names and the turn T names (`kinematics.ik_status`; without T the turn nearest `q_ref`), or
    without S the branch nearest `q_ref` (the configuration the arm is in). The one place S and T are
    read.

    Args:
        robot: the arm (with the program's tool)
        pose: the target pose (4, 4) [m]
        status: KUKA's status S, or None
        turn: KUKA's turn T, or None
        q_ref: the configuration the arm is in (6,) [rad], or None: `home`
    """
    if status is not None:
        return ik_status(robot, pose, status, turn, q_ref)
    q: Array = robot.follow(pose[None], q_ref, "all").q[0]
    return q


def load(
    path: str | os.PathLike[str],
    config: str | os.PathLike[str] | None = None,
    tool: int | None = None,
    base: int | None = None,
    inputs: Mapping[int, bool] | None = None,
    stubs: Iterable[str] = (),
) -> Program:
    """Read a KRL program (`path`, a .src; the .dat of the same name beside it is read too) and turn
    it into kr5sim's task.

    Args:
        path: the .src file
        config: a $config.dat with the controller's TOOL_DATA, BASE_DATA, LOAD_DATA, XHOME, DEF_*.
        tool: TOOL_DATA[tool] (with LOAD_DATA[tool]) in force where the program does not set $TOOL
            itself (default: the flange).
        base: BASE_DATA[base] in force where the program does not set $BASE itself (default: the
            robot's base).
        inputs: $IN[n] values (no I/O here: an input not given reads FALSE, and WAIT FOR on one is
            taken as satisfied, both said once).
        stubs: names of subprograms not in the file to treat as doing nothing.

    Raises:
        InputError: a statement outside the subset (file, line, column and statement named), a call
            to a subprogram not in the file, a point outside the arm's reach (its KRL line named).
    """
    src_path = Path(path)
    if src_path.suffix.lower() != ".src":
        raise InputError(f"{path}: a KRL program is a .src file (its .dat beside it is read too)")
    src = _source(src_path, "the KRL program")
    dat_path = _beside(src_path)
    dat = _source(dat_path, "the KRL data list") if dat_path is not None else None
    cfg = _source(Path(config), "the $config.dat") if config is not None else None
    for name, value in (("tool", tool), ("base", base)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise InputError(f"must be a {name.upper()}_DATA number, got {value!r}", arg=name)
    given = {int(k): bool(v) for k, v in (inputs or {}).items()}
    interp = Interpreter(src, dat, cfg, given, {s.upper() for s in stubs}, tool, base)
    builder = _Builder(interp, src_path)
    motions = interp.run()
    return builder.build(motions)


def _source(path: Path, what: str) -> Source:
    text = read_text(path, what)
    return Source(path, text, parse(text, str(path)))


def _beside(src: Path) -> Path | None:
    """The .dat of the same name beside a .src (any case of the suffix), or None."""
    for suffix in (".dat", ".DAT", ".Dat"):
        candidate = src.with_suffix(suffix)
        if candidate.is_file():
            return candidate
    return None


class _Builder:
    """Turns an interpreter's motions into the task (`build`), giving it the kinematics as it runs."""

    def __init__(self, interp: Interpreter, source: Path) -> None:
        self.interp, self.source = interp, source
        self.robot: KR5 | None = None
        self.tool_values: tuple[float, ...] | None = None
        self.q: Array | None = None
        self.last_q: Array | None = None  # the last PTP's axes target [rad], while nothing else moved
        interp.axes_at = self._axes_at
        interp.pose_of = self._pose_of

    def _robot(self, tool: tuple[float, ...]) -> KR5:
        if self.robot is None:
            self.tool_values = tool
            self.robot = KR5(tool=_tool(tool))
        return self.robot

    def _pose_of(self, axes: Array) -> Array:
        motion = self.interp.motions[-1]
        robot = self._robot(motion.tool)
        self.q = kuka_axes_to_theta(axes)
        self._check_limits(robot, self.q, motion)
        out: Array = robot.fk(self.q)
        return out

    def _axes_at(self, pose: Array, motion: Motion) -> Array:
        robot = self._robot(motion.tool)
        status = motion.status if motion.kind == "ptp" else None
        try:
            self.q = configuration(robot, pose, status, motion.turn, self.q)
        except UnreachableError as exc:
            raise UnreachableError(
                f"{self.interp.where_line(motion.line)}: {exc.reason}", None, exc.pose, exc.pose_text
            ) from None
        out: Array = theta_to_kuka_axes(self.q)
        return out

    def build(self, motions: list[Motion]) -> Program:  # noqa: C901
        moving = [m for m in motions if m.kind != "wait"]
        if not moving:
            raise InputError(f"{self.source}: the program commands no motion (PTP, LIN, CIRC)")
        first = moving[0]
        robot = self._robot(first.tool)
        for m in moving[1:]:
            if m.tool != first.tool:
                raise InputError(
                    f"{self.interp.where_line(m.line)}: $TOOL changes from {list(first.tool)} to"
                    f" {list(m.tool)} (mm, deg): kr5sim runs one tool per program"
                )
            if m.load != first.load:
                raise InputError(
                    f"{self.interp.where_line(m.line)}: $LOAD changes: kr5sim runs one load per program"
                )
        start_q = kuka_axes_to_theta(first.axes) if first.axes is not None else None
        if start_q is None:
            assert first.pose is not None
            start_q = self._reach(
                first, lambda: configuration(robot, first.pose, first.status, first.turn, None)
            )
        start = robot.fk(start_q)
        self._check_limits(robot, start_q, first)
        self.last_q = start_q if first.axes is not None else None
        moves: list[dict[str, Any]] = []
        origin: list[Motion] = []
        holds: list[tuple[int, Motion]] = []  # (number of moves before it, the WAIT)
        ends: list[Array] = []  # each move's end pose
        current = start
        started = False
        for m in motions:
            if m is first:
                started = True
                continue
            if m.kind == "wait":
                if started:
                    holds.append((len(moves), m))
                else:
                    self.interp.say(
                        "wait_first",
                        f"{self.interp.where_line(m.line)}: a WAIT SEC before the first motion passes before"
                        " the path starts (the arm is placed at the first motion's target)",
                    )
                continue
            move, end = self._move(robot, m, current)
            if move is None:
                continue
            moves.append(move)
            origin.append(m)
            ends.append(end)
            current = end
        if not moves:
            raise InputError(
                f"{self.interp.where_line(first.line)}: the program moves the arm to one point only"
                " (its first motion is where it starts): nothing to run"
            )
        moves, origin, holds = self._blend(start, moves, origin, ends, holds)
        cartesian = [m.speed for m in origin if m.kind != "ptp"]
        task = {
            "name": self.source.stem,
            "angles": "deg",
            "euler": "abc",
            "start": _vector(start),
            "moves": moves,
            "speed": max(cartesian) if cartesian else first.speed,  # what reports call the path's speed
            "accel": max(first.accel, 1e-6),
        }
        payload = _payload(first.load, self.interp)
        if payload is not None:
            task["payload"] = payload
        where = str(self.source)
        try:
            path = parse_task(task, where, robot, "all", start_q)
        except (InputError, UnreachableError, PlanningError) as exc:
            raise self._named(exc, origin) from None
        segments: list[Any] = []
        lines: list[int] = []
        statements: list[str] = []
        speeds: list[float] = []
        accels: list[float] = []
        assert path.accels is not None
        holds_at = {k: [h for n, h in holds if n == k] for k in {n for n, _ in holds}}
        q, followed = start_q, 0  # the configuration at the end of segments[:followed]
        for k in range(len(path.segments) + 1):
            for hold in holds_at.get(k, []):
                q, followed = self._hold_at(robot, segments[followed:], q), len(segments)
                segments.append(_hold(robot, q, hold.duration))
                followed += 1
                lines.append(hold.line)
                statements.append(hold.text)
                speeds.append(path.speeds[min(k, len(path.segments) - 1)])
                accels.append(path.accels[min(k, len(path.segments) - 1)])
            if k < len(path.segments):
                segments.append(path.segments[k])
                lines.append(origin[k].line)
                statements.append(origin[k].text)
                speeds.append(path.speeds[k])
                accels.append(path.accels[k])
        out = CartesianPath(
            tuple(segments), np.array(speeds), np.array(accels), path.name, None, path.payload, obstacles=()
        )
        tool = robot.tool
        return Program(
            out,
            tool,
            path.payload,
            tuple(lines),
            tuple(statements),
            start_q,
            self.source,
            tuple(self.interp.notes),
        )

    def _blend(
        self,
        start: Array,
        moves: list[dict[str, Any]],
        origin: list[Motion],
        ends: list[Array],
        holds: list[tuple[int, Motion]],
    ) -> tuple[list[dict[str, Any]], list[Motion], list[tuple[int, Motion]]]:
        """C_DIS between two LINs as a circular arc tangent to both, from $APO.CDIS before the corner
        to $APO.CDIS after it (at most half of each line); every other approximate positioning runs
        as an exact stop (said once)."""
        out: list[dict[str, Any]] = []
        made: list[Motion] = []
        shift = [0] * (len(moves) + 1)  # arcs inserted before move k
        begin = start  # where move k starts (after the previous arc)
        waits = {n for n, _ in holds}
        for k, (move, m) in enumerate(zip(moves, origin, strict=True)):
            shift[k + 1] = shift[k]
            nxt = k + 1 < len(moves) and moves[k + 1]["type"] == "line" and k + 1 not in waits
            arc = None
            if m.approx == "C_DIS" and m.kind == "lin" and nxt and m.blend > 0:
                arc = _fillet(begin, ends[k], ends[k + 1], m.blend * 1e-3)
            if arc is None:
                if m.approx is not None:
                    self.interp.say(
                        f"approx{m.approx}{m.kind}",
                        f"{self.interp.where_line(m.line)}: {m.approx} on this {m.kind.upper()} runs as an"
                        " exact stop (kr5sim blends C_DIS between two LINs, with $APO.CDIS > 0, only)",
                    )
                out.append(move)
                made.append(m)
                begin = ends[k]
                continue
            tangent_in, circle, begin = arc
            out.append({**move, "to": _vector(tangent_in)})
            out.append({**circle, "speed": m.speed, "accel": m.accel})
            made.extend([m, m])
            shift[k + 1] += 1
            self.interp.say(
                "blend",
                f"{self.interp.where_line(m.line)}: C_DIS between LINs is blended by a circular arc"
                f" tangent to both lines ({m.blend:g} mm before and after the corner, at most half of each"
                " line); the speed still ramps to rest at every segment's end (a trapezoid per segment)",
            )
        return out, made, [(n + shift[n], h) for n, h in holds]

    def _hold_at(self, robot: KR5, segments: list[Any], q: Array) -> Array:
        """The configuration [rad] at the end of `segments` (from `q`, the one at their start), by the
        branch following `Chain` carries a task's configuration with."""
        for seg in segments:
            if getattr(seg, "timed", False):
                q = seg.trajectory.q_goal
            else:
                poses = seg.evaluate(np.linspace(0.0, seg.length, HOLD_FOLLOW_SAMPLES))[0]
                q = robot.follow(poses, q, "all").q[-1]
        return q

    def _reach(self, motion: Motion, solve: Any) -> Array:
        try:
            out: Array = solve()
            return out
        except UnreachableError as exc:
            raise UnreachableError(
                f"{self.interp.where_line(motion.line)}: {exc.reason}", None, exc.pose, exc.pose_text
            ) from None

    def _check_limits(self, robot: KR5, q: Array, motion: Motion) -> None:
        """InputError naming the motion's line where configuration q [rad] leaves the axis ranges."""
        if robot.within_limits(q):
            return
        axes = theta_to_kuka_axes(q)
        ends = theta_to_kuka_axes(robot.joint_limits.T)  # (2, 6): A at each end of theta's range [deg]
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        out = [
            f"A{j + 1} = {axes[j]:.2f} deg (range {lo[j]:.0f} .. {hi[j]:.0f})"
            for j in np.flatnonzero((axes < lo - 1e-9) | (axes > hi + 1e-9))
        ]
        raise InputError(
            f"{self.interp.where_line(motion.line)}: the point puts {', '.join(out)} outside the KR5 Arc's"
            " axis ranges (a program for another arm?)"
        )

    def _move(self, robot: KR5, m: Motion, current: Array) -> tuple[dict[str, Any] | None, Array]:
        """The task-file move of motion `m` from pose `current` (None: it moves nothing), and its end."""
        if m.kind != "ptp" or m.axes is None:
            self.last_q = None
        if m.kind == "ptp":
            if m.axes is not None:
                q = kuka_axes_to_theta(m.axes)
                self._check_limits(robot, q, m)
                end = robot.fk(q)
                move: dict[str, Any] = {
                    "type": "ptp",
                    "joints": np.degrees(q).tolist(),
                    "override": m.percent,
                }
                same = self.last_q is not None and np.allclose(q, self.last_q, rtol=0.0, atol=1e-12)
                self.last_q = q
                return (None, current) if same else (move, end)
            assert m.pose is not None
            if _same(m.pose, current):
                return None, current
            if m.status is not None:
                before = None if m.before is None else kuka_axes_to_theta(m.before)
                q = self._reach(m, lambda: configuration(robot, m.pose, m.status, m.turn, before))
                return {"type": "ptp", "joints": np.degrees(q).tolist(), "override": m.percent}, robot.fk(q)
            return {"type": "ptp", "to": _vector(m.pose), "branch": "nearest", "override": m.percent}, m.pose
        assert m.pose is not None
        if m.kind == "lin":
            if _same(m.pose, current):
                return None, current
            return {"type": "line", "to": _vector(m.pose), "speed": m.speed, "accel": m.accel}, m.pose
        assert m.aux is not None
        return _circle(current, m, self.interp), _circle_end(current, m)

    def _named(self, exc: Kr5simError, origin: list[Motion]) -> Kr5simError:
        """A task error ('....moves[k]: ...') naming the KRL line of move k."""
        text = str(exc.reason if isinstance(exc, UnreachableError) else exc)
        found = re.search(r"moves\[(\d+)\]", text)
        if found is None:
            return exc
        m = origin[int(found.group(1))]
        message = text.split(": ", 1)[1] if ": " in text else text
        where = self.interp.where_line(m.line)
        if isinstance(exc, UnreachableError):
            return UnreachableError(f"{where}: {message}", None, exc.pose, exc.pose_text)
        return InputError(f"{where}: {message}")


def _tool(values: tuple[float, ...]) -> Tool:
    """The kr5sim Tool of $TOOL's X, Y, Z [mm], A, B, C [deg] (KUKA's flange frame)."""
    text = ",".join(f"{k} {v:g}" for k, v in zip("XYZABC", values, strict=True))
    return dataclasses.replace(get_tool(kuka_to_pose(list(values))), name=f"$TOOL {{{text}}}")


def _vector(pose: Array) -> list[float]:
    """[x, y, z [m], A, B, C [deg]] of a pose, as a task file with euler = "abc" writes it."""
    v = pose_to_kuka(pose)
    return [float(v[0]) / 1e3, float(v[1]) / 1e3, float(v[2]) / 1e3, *(float(a) for a in v[3:])]


def _same(a: Array, b: Array) -> bool:
    turn = np.linalg.norm(a[:3, :3] - b[:3, :3])
    return bool(np.linalg.norm(a[:3, 3] - b[:3, 3]) < SAME_POSITION_M and turn < 1e-9)


def _circle_geometry(p0: Array, p1: Array, p2: Array) -> tuple[Array, float, Array, float]:
    """Centre (3,) [m], radius [m], unit normal (3,) (start -> aux -> target counter-clockwise about
    it) and the angle [rad] from start to target through aux, of three points."""
    a, b = p1 - p0, p2 - p0
    n = np.cross(a, b)
    nn = float(n @ n)
    if nn < 1e-18:
        raise InputError("the start, auxiliary and target points lie on one line: no circle")
    center = p0 + (np.cross(n, a) * float(b @ b) + np.cross(b, n) * float(a @ a)) / (2.0 * nn)
    normal = n / np.sqrt(nn)
    radius = float(np.linalg.norm(p0 - center))
    u = (p0 - center) / radius
    v = np.cross(normal, u)
    end = p2 - center
    angle = float(np.arctan2(end @ v, end @ u)) % (2 * np.pi)
    return center, radius, normal, angle


def _circle(current: Array, m: Motion, interp: Interpreter) -> dict[str, Any]:
    assert m.aux is not None and m.pose is not None
    try:
        center, radius, normal, angle = _circle_geometry(current[:3, 3], m.aux[:3, 3], m.pose[:3, 3])
    except InputError as exc:
        raise InputError(f"{interp.where_line(m.line)}: {exc}") from None
    sweep = np.degrees(angle) if m.angle is None else float(m.angle)
    if sweep == 0.0:
        raise InputError(f"{interp.where_line(m.line)}: CA 0: the arc has no length")
    return {
        "type": "circle",
        "center": center.tolist(),
        "radius": radius,
        "normal": normal.tolist(),
        "sweep": sweep,
        "orientation": matrix_to_abc(m.pose[:3, :3]).tolist(),
        "speed": m.speed,
        "accel": m.accel,
    }


def _circle_end(current: Array, m: Motion) -> Array:
    assert m.aux is not None and m.pose is not None
    center, radius, normal, angle = _circle_geometry(current[:3, 3], m.aux[:3, 3], m.pose[:3, 3])
    sweep = angle if m.angle is None else np.radians(float(m.angle))
    u = (current[:3, 3] - center) / radius
    end: Array = np.array(m.pose, dtype=np.float64)
    end[:3, 3] = center + radius * (np.cos(sweep) * u + np.sin(sweep) * np.cross(normal, u))
    return end


def _along(start: Array, end: Array, u: float) -> Array:
    """The pose a line from `start` to `end` (4, 4) passes at fraction u, as `planning.Line` turns."""
    turn = matrix_to_rotvec(start[:3, :3].T @ end[:3, :3])
    out: Array = make_pose(
        start[:3, 3] + u * (end[:3, 3] - start[:3, 3]), start[:3, :3] @ rotvec_to_matrix(u * turn)
    )
    return out


def _fillet(a: Array, c: Array, b: Array, distance: float) -> tuple[Array, dict[str, Any], Array] | None:
    """The arc tangent to the lines a -> c and c -> b (poses (4, 4) [m]) at `distance` [m] from the
    corner c (at most half of each line): the tangent pose on the first line, the circle move (task
    form) and its end pose on the second; None for lines in one direction or turning back."""
    first, second = c[:3, 3] - a[:3, 3], b[:3, 3] - c[:3, 3]
    l1, l2 = float(np.linalg.norm(first)), float(np.linalg.norm(second))
    if l1 < 1e-9 or l2 < 1e-9:
        return None
    u1, u2 = first / l1, second / l2
    turn = float(np.arccos(np.clip(u1 @ u2, -1.0, 1.0)))
    if turn < 1e-6 or turn > np.pi - 1e-6:
        return None
    d = min(distance, l1 / 2.0, l2 / 2.0)
    p_in, p_out = _along(a, c, 1.0 - d / l1), _along(c, b, d / l2)
    radius = d / np.tan(turn / 2.0)
    inward = u2 - (u2 @ u1) * u1
    center = p_in[:3, 3] + radius * inward / np.linalg.norm(inward)
    normal = np.cross(u1, u2)
    circle = {
        "type": "circle",
        "center": center.tolist(),
        "radius": float(radius),
        "normal": (normal / np.linalg.norm(normal)).tolist(),
        "sweep": float(np.degrees(turn)),
        "orientation": matrix_to_abc(p_out[:3, :3]).tolist(),
    }
    end = p_out.copy()
    end[:3, 3] = center + radius * (
        np.cos(turn) * (p_in[:3, 3] - center) / radius
        + np.sin(turn) * np.cross(normal / np.linalg.norm(normal), (p_in[:3, 3] - center) / radius)
    )
    return p_in, circle, end


def _hold(robot: KR5, q: Array, seconds: float) -> PTP:
    """A WAIT SEC: the arm at rest in configuration q [rad] for `seconds` [s], as a timed segment."""
    phases = np.zeros((6, 8, 5))
    phases[:, :, 1] = q[:, None]
    zero = np.zeros(6)
    arrays = [np.array(x) for x in (q, q, robot.max_speed, zero + 1.0, zero + 1.0, phases)]
    for arr in arrays:
        arr.flags.writeable = False
    q0, q1, speed, accel, jerk, table = arrays
    return PTP(JointTrajectory(q0, q1, float(seconds), 1.0, speed, accel, jerk, table), robot)


def _payload(load: dict[str, Any], interp: Interpreter) -> dict[str, Any] | None:
    """$LOAD as a task file's payload table (None: M = -1, KUKA's "no load data", or 0)."""
    mass = float(load.get("M", -1.0))
    if mass <= 0:
        return None
    cm, j = load["CM"], load["J"]
    if any(abs(a) > 0 for a in cm[3:]) and len({round(x, 12) for x in j}) > 1:
        interp.say(
            "load_axes",
            f"{interp.src.path}: $LOAD's CM turns the inertia's axes (A, B, C = {list(cm[3:])}):"
            " kr5sim takes J about the flange's axes",
        )
    out: dict[str, Any] = {"mass_kg": mass, "com_mm": [float(c) for c in cm[:3]]}
    if any(x > 0 for x in j):
        out["inertia_kg_m2"] = [float(x) for x in j]
    return out
