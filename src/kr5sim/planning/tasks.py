"""Task files: paths written in TOML, and the paper's two paths built in as `line` and `circle`.

A task file (see examples/ and "Task files" in docs/guide/paths.md)::

    name = "square"            # optional, shown in reports
    speed = 0.25               # Cartesian speed [m/s] for every move (default 0.25)
    accel = 1.0                # optional [m/s^2]: trapezoidal profile per move (default: constant speed)
    angles = "deg"             # unit of phi, theta, psi and sweep: "deg" (default) or "rad"
    euler = "zyz"              # orientations as ZYZ phi, theta, psi (default) or "abc": KUKA's A, B, C
    start = "a"                # a name from [poses], or [x, y, z, phi, theta, psi]

    [poses]                    # x, y, z [m] and ZYZ Euler angles phi, theta, psi
    a = [0.8, -0.2, 1.0, 0, 0, 180]

    [[moves]]
    type = "line"              # straight line to `to` (a name or six numbers)
    to = "b"
    speed = 0.1                # optional, this move only (so is accel)

    [[moves]]
    type = "circle"            # arc from the current point, which must lie on the circle
    center = [0.8, 0, 0.9]     # [m]
    radius = 0.3               # [m]
    normal = [0, 0, 1]         # axis; counter-clockwise seen from its tip
    sweep = 360                # optional arc angle (default one full turn; negative: clockwise)
    orientation = [0, 0, 180]  # optional orientation at the end (slerped); default: kept

With `euler = "abc"` every orientation in the file (poses, start, `to`, a circle's `orientation`) is
KUKA's A, B, C [deg], R = Rz(A) Ry(B) Rx(C); positions stay metres. One convention per file.

    base = [1.0, 0.2, 0.5, 90, 0, 0]  # optional: a workpiece frame (KUKA BASE_DATA) the file's poses,
                                      # circle centres, normals and orientations are given in
    tool = "torch"                    # optional: the tool (models/tools.toml name or a TOML file,
                                      # a relative one beside the task file)
    override = 40                     # optional [%]: the PTP moves' speed (default 100)

    [[moves]]
    type = "ptp"                      # a joint-space move (ruckig: all axes start and stop together)
    to = "b"                          # to a pose, on `branch` (default "nearest"), or joints = [...]
                                      # (theta1..6, the file's unit) or axes = [...] (A1..A6 [deg])

    [[moves]]
    type = "ptp"
    to = {pose = "b", s = 6, t = 50}  # KUKA's status S and turn T pick the target's configuration as
                                      # a KRC does (`kr5sim.kinematics.status`); t optional: the turn
                                      # nearest where the arm is. Not with `branch`.

A pose may be a table {pose = [...] or a pose's name, s = S, t = T} wherever a PTP move's `to`, the
`start` or a [poses] entry takes one (`b = {pose = [0.7, 0.3, 0.9, 0, 90, 0], s = 6}`). On `start`
S and T pick the configuration the path starts in (`CartesianPath.q_start`: the plan starts there,
the run's q_start only breaking ties); on a PTP move's `to` the move's goal. A line keeps the branch
it is on (a KRC ignores S and T in LIN moves): a named pose with S and T may be its `to`, a table
may not; an obstacle's pose takes none. An S or T without a solution is refused naming its key.

    [obstacles.fixture]               # optional: boxes, cylinders, spheres the arm must not touch
    shape = "box"                     # size: half sizes (box), radius and half height, radius [m]
    size = [0.1, 0.2, 0.3]
    pose = [1.0, 0.0, 0.3, 0, 0, 0]   # in the file's base frame and convention

Limits, checked before the moves are read: at most `MAX_MOVES` moves; the file a regular file of at
most `toml_reader.MAX_FILE_BYTES`, tables and arrays nested at most `toml_reader.MAX_DEPTH` deep
(`kr5sim.files.read_toml`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kr5sim.errors import InputError, UnreachableError
from kr5sim.files import check_depth, read_toml
from kr5sim.geometry import make_pose, vector_to_pose
from kr5sim.kinematics import KR5
from kr5sim.planning import path as paths
from kr5sim.planning.moves import Chain
from kr5sim.planning.path import CartesianPath, retime
from kr5sim.planning.segments import Segment
from kr5sim.planning.task_moves import Poses, Status, ptp_move, segment_of
from kr5sim.planning.toml_reader import MAX_DEPTH, MAX_FILE_BYTES, Reader, finite_float, short

DEFAULT_SPEED = 0.25  # [m/s] the paper's paths in kr5sim's simulations (the paper gives no speed)
# [m/s^2] the built-in paths' profile by name (a LIN move's ramp; accel 0: the paper's constant speed,
# which `paper_line()` and `paper_circle()` keep)
BUILTIN_ACCEL = 1.0
"""The built-in paths' acceleration by name [m/s^2] (a LIN move's ramp; `paper_line()` and `paper_circle()`
keep the paper's constant speed)."""
MAX_MOVES = 10_000  # a task with more [[moves]] than this is refused before any is read

# The paper's experiments (section 3), in metres and radians.
PAPER_LINE = ([0.8, -0.4, 1.0, 0.0, 0.0, np.pi], [0.6, 0.4, 1.0, 0.0, 0.0, np.pi])
PAPER_CIRCLE_CENTER, PAPER_CIRCLE_RADIUS = (0.8, 0.0, 0.9), 0.3
PAPER_CIRCLE_NORMAL = (0.0, 0.0, 1.0)  # parallel to joint axis 1
PAPER_CIRCLE_START = [1.1, 0.0, 0.9, 0.0, 0.0, np.pi]  # not given by the paper: our choice
BUILTIN = ("line", "circle")
"""The built-in paths: the paper's line and circle."""


def paper_line(speed: float = DEFAULT_SPEED, accel: float | None = None) -> CartesianPath:
    """The paper's straight line, [0.8, -0.4, 1, 0, 0, pi] to [0.6, 0.4, 1, 0, 0, pi].

    Args:
        speed: Cartesian speed [m/s]
        accel: acceleration limit [m/s^2]; None: constant speed
    """
    start, end = (vector_to_pose(v) for v in PAPER_LINE)
    return paths.line(start, end, speed, accel, name="line")


def paper_circle(speed: float = DEFAULT_SPEED, accel: float | None = None) -> CartesianPath:
    """The paper's circle: centre (0.8, 0, 0.9) m, radius 0.3 m, vertical axis, one turn, constant
    orientation (0, 0, pi), starting at (1.1, 0, 0.9) and running counter-clockwise seen from above.

    Args:
        speed: Cartesian speed [m/s]
        accel: acceleration limit [m/s^2]; None: constant speed
    """
    start = vector_to_pose(PAPER_CIRCLE_START)
    return paths.circle(
        PAPER_CIRCLE_CENTER, PAPER_CIRCLE_RADIUS, PAPER_CIRCLE_NORMAL, start, speed, accel=accel
    )


def load_path(
    spec: str,
    speed: float | None = None,
    accel: float | None = None,
    robot: KR5 | None = None,
    criterion: str = "all",
    q_start: ArrayLike | None = None,
    override: float | None = None,
) -> CartesianPath:
    """`line`, `circle` (the paper's, at `DEFAULT_SPEED` with a `BUILTIN_ACCEL` ramp) or a TOML task
    file; `speed`/`accel` override the task's (accel 0: constant speed); the rest resolves its PTP
    moves (see `parse_task`).

    Args:
        spec: "line", "circle" or a TOML task file's name
        speed: Cartesian speed of every move [m/s]; None: the task's
        accel: acceleration limit of every move [m/s^2]; 0: constant speed; None: the task's
        robot: the kinematics its PTP moves are resolved with; None: `KR5` with the task's tool
        criterion: the start's branch selection criterion (`CRITERIA`)
        q_start: the configuration the arm starts from (6,) [rad]; None: `home`
        override: the PTP moves' speed override [%]; None: the task's

    Raises:
        InputError: not a builtin nor an existing file, or the file is not a valid task (naming the key).
    """
    if not isinstance(spec, str | os.PathLike):
        raise InputError(f"must be 'line', 'circle' or a task file's name, got {spec!r}", arg="path")
    spec = str(spec)
    if spec in BUILTIN:
        build = paper_line if spec == "line" else paper_circle
        return build(
            DEFAULT_SPEED if speed is None else speed, BUILTIN_ACCEL if accel is None else accel or None
        )
    file = Path(spec)
    try:
        exists = file.exists()
    except (OSError, ValueError):  # a name too long, a NUL in it
        exists = False
    if not exists:
        raise InputError("not 'line', 'circle' or an existing TOML task file", arg="path", value=spec)
    data = read_toml(file, "the task file", MAX_FILE_BYTES, MAX_DEPTH)
    path = parse_task(data, str(file), robot, criterion, q_start, override, folder=file.resolve().parent)
    if speed is not None or accel is not None:
        path = retime(path, speed, accel)
    return path


_TOP_KEYS = {
    "name",
    "speed",
    "accel",
    "angles",
    "euler",
    "start",
    "poses",
    "moves",
    "base",
    "tool",
    "payload",
    "obstacles",
    "override",
}
SHAPES = {"box": 3, "cylinder": 2, "sphere": 1}  # shape -> sizes: half sizes; radius, half height; radius
"""An obstacle's shapes and their number of sizes: box (half sizes x, y, z), cylinder (radius, half
height), sphere (radius) [m]."""
_PAYLOAD_KEYS = {"mass_kg", "com_mm", "inertia_kg_m2"}


def parse_task(
    data: dict[str, Any],
    where: str = "task",
    robot: KR5 | None = None,
    criterion: str = "all",
    q_start: ArrayLike | None = None,
    override: float | None = None,
    *,
    folder: str | os.PathLike[str] | None = None,
) -> CartesianPath:
    """Build the `CartesianPath` a parsed TOML task describes; errors name the offending key.

    PTP moves are resolved here, from the configuration the arm has at their start: the start
    configuration (`criterion` from `q_start`, as the planners take it) carried along the lines and
    circles before them by the closed-form IK's branch following. `robot` (default: `KR5` with the
    task's tool) gives the kinematics; `override` [%] replaces the task's PTP override. A relative
    tool file (`tool = "torch.toml"`) is taken from `folder` (`load_path`: the task file's folder;
    None: kept as given, so relative to the working directory).

    Args:
        data: the parsed TOML table
        where: the task's name or file, for error messages
        robot: the kinematics; None: `KR5` with the task's tool
        criterion: the start's branch selection criterion (`CRITERIA`)
        q_start: the configuration the arm starts from (6,) [rad]; None: `home`
        override: the PTP moves' speed override [%]; None: the task's
        folder: where a relative tool file is; None: the working directory

    Raises:
        InputError: naming the offending key.
    """
    if not isinstance(data, dict):
        raise InputError(f"{where}: a task is a TOML table (a dict), got {short(data)}")
    check_depth(data, where, MAX_DEPTH)
    top = Reader(data, where, _TOP_KEYS)
    poses = Poses(data, where)
    speed = top.number("speed", DEFAULT_SPEED, positive=True)
    accel = top.number("accel", positive=True) if top.has("accel") else None
    if "start" not in data:
        raise InputError(f"{where}: missing key 'start' (a pose name or [x, y, z, phi, theta, psi])")
    current = poses.of(data["start"], f"{where}.start")
    moves = data.get("moves")
    if not isinstance(moves, list) or not moves or not all(isinstance(m, dict) for m in moves):
        raise InputError(f"{where}: needs at least one [[moves]] table (type = 'line', 'circle' or 'ptp')")
    if len(moves) > MAX_MOVES:
        raise InputError(f"{where}: {len(moves):,} moves, more than {MAX_MOVES:,}: split the task into files")
    tool = _tool(data, where, folder)
    chain = Chain(robot, tool, criterion, q_start, current, override)
    chain.q = start_q = _start_configuration(chain, poses.status(data["start"], f"{where}.start"), where)
    segments: list[Segment] = []
    speeds, accels = [], []
    for k, move in enumerate(moves):
        key = f"{where}.moves[{k}]"
        if move.get("type") == "ptp":
            segments.append(ptp_move(chain, move, key, poses, top))
            speeds.append(speed)
            accels.append(accel)
            current = make_pose(segments[-1].end[:3, 3], segments[-1].end[:3, :3])
            continue
        segment, m = segment_of(move, key, current, poses)
        chain.along(segment)
        segments.append(segment)
        speeds.append(m.number("speed", speed, positive=True))
        accels.append(m.number("accel", positive=True) if m.has("accel") else accel)
        current = make_pose(segment.end[:3, 3], segment.end[:3, :3])
    if any(a is None for a in accels) and any(a is not None for a in accels):
        raise InputError(f"{where}: give accel for every move or for none (one profile per path)")
    name = data.get("name", Path(where).stem)
    if not isinstance(name, str):
        raise InputError(f"{where}.name: must be a string, got {name!r}")
    accel_arr = None if accels[0] is None else np.array(accels, dtype=np.float64)
    obstacles = _obstacles(data, where, poses)
    return CartesianPath(
        tuple(segments),
        np.array(speeds),
        accel_arr,
        name,
        tool,
        _payload(data, where),
        obstacles=obstacles,
        q_start=start_q,
    )


def _start_configuration(chain: Chain, status: Status | None, where: str) -> np.ndarray | None:
    """The configuration [rad] the start pose's KUKA status and turn pick, as a KRC's first PTP with
    S and T does (the turn nearest the chain's q_start where T is not given); None without them."""
    if status is None:
        return None
    try:
        q_ref = None if chain.q_start is None else np.asarray(chain.q_start, dtype=np.float64)
        return chain.robot.ik_status(chain.start, *status, q_ref=q_ref)
    except UnreachableError as exc:
        raise UnreachableError(f"{where}.start: {exc.reason}", None, exc.pose, exc.pose_text) from None


def _tool(data: dict[str, Any], where: str, folder: str | os.PathLike[str] | None) -> str | None:
    """The task's `tool`: a name, a TOML file (a relative one taken from `folder`), or b6 [m] as text
    (the shorthand --tool takes)."""
    tool = data.get("tool")
    if finite_float(tool) is not None:
        return str(finite_float(tool))
    if tool is not None and (not isinstance(tool, str) or not tool.strip()):
        raise InputError(f"{where}.tool: must be a tool's name, a TOML file or b6 [m], got {short(tool)}")
    if tool is not None and folder is not None and tool.endswith(".toml") and not Path(tool).is_absolute():
        return str(Path(folder) / tool)  # beside the task file, wherever the command runs
    return tool


def _obstacles(data: dict[str, Any], where: str, poses: Poses) -> tuple[dict[str, Any], ...]:
    """The task's [obstacles.NAME] tables: shape, size [m] and pose (in the file's base frame and
    convention), as dicts with the pose in the robot's base frame."""
    tables = data.get("obstacles", {})
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise InputError(f"{where}.obstacles: must be tables [obstacles.NAME] with shape, size and pose")
    out = []
    for name, table in tables.items():
        key = f"{where}.obstacles.{name}"
        reader = Reader(table, key, {"shape", "size", "pose"})
        shape = table.get("shape")
        if shape not in SHAPES:
            raise InputError(f"{key}.shape: must be one of {', '.join(SHAPES)}, got {short(shape)}")
        size = reader.vector("size", SHAPES[shape])
        if not (size > 0).all():
            raise InputError(f"{key}.size: must be > 0 m, got {size.tolist()}")
        if not reader.has("pose"):
            raise InputError(f"{key}: missing key 'pose' (a pose name or [x, y, z, phi, theta, psi])")
        if poses.status(table["pose"], f"{key}.pose") is not None:
            raise InputError(
                f"{key}.pose: an obstacle has no KUKA status and turn: give six numbers or a name"
            )
        pose = poses.of(table["pose"], f"{key}.pose")
        out.append({"name": str(name), "shape": shape, "size": size.tolist(), "pose": pose.tolist()})
    return tuple(out)


def _payload(data: dict[str, Any], where: str) -> dict[str, Any] | None:
    """The task's `payload` table (mass_kg, and optionally com_mm and inertia_kg_m2), its numbers
    checked here and its physics when it is simulated."""
    if "payload" not in data:
        return None
    table = data["payload"]
    key = f"{where}.payload"
    if not isinstance(table, dict):
        raise InputError(f"{key}: must be a table with mass_kg (and com_mm = [x, y, z], inertia_kg_m2)")
    reader = Reader(table, key, _PAYLOAD_KEYS)  # a misspelt key first
    out: dict[str, Any] = {"mass_kg": reader.number("mass_kg", positive=True)}
    for name in ("com_mm", "inertia_kg_m2"):
        if reader.has(name):
            out[name] = reader.vector(name, 3).tolist()
    return out
