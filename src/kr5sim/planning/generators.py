"""Seeded generators of sweep paths: random reachable lines and circles, and lines that pass a wrist
singularity or run to a joint limit on purpose.

Each generator is `(rng, count, table, robot) -> list[dict]` of JSON-able path definitions (metres,
radians ZYZ; a sweep spec's [[paths]]). Path k is drawn from its own generator, seeded by the k-th
number `rng` gives, so path k depends on (seed, entry, k) only: a larger `count` keeps the first paths.
"Reachable" means both ends (and a circle's start and 8 points on it) have an IK branch inside the joint
limits; nothing else is filtered: the sweep is there to measure the planners' failures. Errors are
InputErrors that start with the table's key (`box: ...`); `load_spec` adds the file and the entry.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from kr5sim.errors import InputError, Kr5simError
from kr5sim.geometry import matrix_to_zyz, vector_to_pose
from kr5sim.kinematics import KR5
from kr5sim.planning.path import CartesianPath, circle, line
from kr5sim.planning.tasks import load_path

Definition = dict[str, Any]
Draw = Callable[[np.random.Generator], Definition | None]  # one attempt: a path or None (rejected)

DEFAULT_BOX = ((0.5, 1.0), (-0.4, 0.4), (0.6, 1.2))  # [m] x, y, z ranges
DEFAULT_LENGTH = (0.2, 0.4)  # [m]
DEFAULT_RADIUS = (0.1, 0.2)  # [m]
DEFAULT_TILT_DEG = 30.0
FLOOR_Z = 0.3  # [m] without a box, singular and limit lines keep both ends above this
SINGULAR_RAD = 1e-3  # singular lines pass within this of theta5 = 0 [rad]
DEFAULT_MARGIN_DEG = 3.0  # limit lines end within this of a joint limit [deg]
LIMIT_JOINTS = (0, 1, 2, 4)  # joints 1, 2, 3, 5: 4 and 6 span more than a turn, so have no hard edge
INNER = 0.2  # [rad] the other joints of singular and limit lines stay this far inside their limits
DRAWS_PER_PATH = 100
BUILD_SPEED, BUILD_ACCEL = 0.25, 1.0  # [m/s], [m/s^2] `path_of`'s lines and circles


def _number(table: dict[str, Any], key: str, default: float, lo: float, hi: float) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
        raise InputError(f"{key}: must be a number in [{lo:g}, {hi:g}], got {value!r}")
    return float(value)


def _pair(value: Any, key: str, positive: bool) -> tuple[float, float]:
    ok = isinstance(value, list | tuple) and len(value) == 2
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if not ok or not np.all(np.isfinite(value)) or value[0] > value[1] or (positive and value[0] <= 0):
        what = "0 < min <= max" if positive else "min <= max"
        raise InputError(f"{key}: must be [min, max] ({what}), got {value!r}")
    return float(value[0]), float(value[1])


def _random_table(table: dict[str, Any], size: str, default: tuple[float, float]) -> tuple[Any, ...]:
    """A random line's or circle's table: its box (3, 2) [m] (default `DEFAULT_BOX`), its `size` range
    (`length` or `radius`, [min, max] [m]) and `tilt_deg` [deg], each checked."""
    _known(table, {"box", size, "tilt_deg"})
    box = _box(table)
    box = np.array(DEFAULT_BOX) if box is None else box
    sizes = _pair(table.get(size, list(default)), size, positive=True)
    return box, sizes, _number(table, "tilt_deg", DEFAULT_TILT_DEG, 0.0, 180.0)


def _box(table: dict[str, Any]) -> np.ndarray | None:
    """The table's box (3, 2) [m], or None if it has none."""
    if "box" not in table:
        return None
    value = table["box"]
    if not isinstance(value, list) or len(value) != 3:
        raise InputError(f"box: must be [[x0, x1], [y0, y1], [z0, z1]] [m], got {value!r}")
    return np.array([_pair(v, f"box[{i}]", positive=False) for i, v in enumerate(value)])


def _known(table: dict[str, Any], known: set[str]) -> None:
    unknown = sorted(set(table) - known - {"generator", "count"})
    if unknown:
        raise InputError(f"{unknown[0]}: unknown key (known: count, {', '.join(sorted(known))})")


def _inside(points: np.ndarray, box: np.ndarray | None) -> bool:
    if box is None:
        return bool(np.all(points[..., 2] >= FLOOR_Z))
    return bool(np.all((points >= box[:, 0]) & (points <= box[:, 1])))


def _reachable(robot: KR5, poses: np.ndarray) -> bool:
    return bool(robot.ik(poses, check=False).within_limits.any(axis=-1).all())


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return np.asarray(v / np.linalg.norm(v))


def _cap(rng: np.random.Generator, tilt_deg: float) -> np.ndarray:
    """A unit vector within `tilt_deg` of +z, uniform on that cap."""
    cos_a, turn = rng.uniform(np.cos(np.radians(tilt_deg)), 1.0), rng.uniform(-np.pi, np.pi)
    sin_a = np.sqrt(max(0.0, 1.0 - cos_a**2))
    return np.array([sin_a * np.cos(turn), sin_a * np.sin(turn), cos_a])


def _facing(rng: np.random.Generator, z: np.ndarray) -> np.ndarray:
    """A rotation with z axis `z` (unit), turned at random about it."""
    x = np.cross(z, _unit(rng))
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _vector(position: np.ndarray, rotation: np.ndarray) -> list[float]:
    """[x, y, z, phi, theta, psi] as plain floats."""
    return [float(v) for v in (*position, *matrix_to_zyz(rotation))]


def _line(start: np.ndarray, end: np.ndarray, rotation: np.ndarray, label: str) -> Definition:
    return {"kind": "line", "start": _vector(start, rotation), "end": _vector(end, rotation), "label": label}


def draw_paths(rng: np.random.Generator, count: int, draw: Draw, what: str) -> list[Definition]:
    """`count` paths of `draw`, path k from its own seed; refuses if 100 x count attempts fall short."""
    seeds = rng.integers(0, 2**63 - 1, size=count)
    budget, out = DRAWS_PER_PATH * count, list[Definition]()
    for seed in seeds:
        own = np.random.default_rng(int(seed))
        while True:
            if budget == 0:
                raise InputError(
                    f"count: {DRAWS_PER_PATH} x {count} draws found only {len(out)} reachable {what}:"
                    " widen the box or shorten the paths"
                )
            budget -= 1
            found = draw(own)
            if found is not None:
                out.append(found)
                break
    return out


def random_lines(rng: np.random.Generator, count: int, table: dict[str, Any], robot: KR5) -> list[Definition]:
    """Lines with both ends in `box` [m], `length` = [min, max] [m], the orientation held, its tool axis
    within `tilt_deg` of pointing down."""
    box, lengths, tilt = _random_table(table, "length", DEFAULT_LENGTH)

    def draw(own: np.random.Generator) -> Definition | None:
        start = own.uniform(box[:, 0], box[:, 1])
        end = start + own.uniform(*lengths) * _unit(own)
        rot = _facing(own, -_cap(own, tilt))
        poses = np.stack([vector_to_pose(_vector(p, rot)) for p in (start, end)])
        if not _inside(end, box) or not _reachable(robot, poses):
            return None
        return _line(start, end, rot, "")

    return _labelled(draw_paths(rng, count, draw, "lines"), "random_lines")


def random_circles(
    rng: np.random.Generator, count: int, table: dict[str, Any], robot: KR5
) -> list[Definition]:
    """Full circles with the centre in `box` [m], `radius` = [min, max] [m], the normal within `tilt_deg`
    of vertical, the tool along minus the normal (turned at random about it), its orientation held."""
    box, radii, tilt = _random_table(table, "radius", DEFAULT_RADIUS)

    def draw(own: np.random.Generator) -> Definition | None:
        center, radius = own.uniform(box[:, 0], box[:, 1]), own.uniform(*radii)
        normal = _cap(own, tilt)
        rot = _facing(own, -normal)
        u = np.cross(normal, _unit(own))
        u /= np.linalg.norm(u)
        v = np.cross(normal, u)
        angles = np.linspace(0.0, 2 * np.pi, 9)[:-1]
        points = center + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
        if not _reachable(robot, np.stack([vector_to_pose(_vector(p, rot)) for p in points])):
            return None
        center_, normal_ = [float(c) for c in center], [float(n) for n in normal]
        return {
            "kind": "circle",
            "center": center_,
            "radius": float(radius),
            "normal": normal_,
            "start": _vector(points[0], rot),
            "label": "",
        }

    return _labelled(draw_paths(rng, count, draw, "circles"), "random_circles")


def _through(
    robot: KR5,
    own: np.random.Generator,
    q: np.ndarray,
    lengths: tuple[float, float],
    box: np.ndarray | None,
    at_end: bool,
) -> tuple[Definition, float] | None:
    """A line with orientation held through FK(q), at a random fraction of it (or at its end), and the
    distance [m] from its start to FK(q); None if an end leaves the box or is unreachable."""
    pose = robot.fk(q)
    length, fraction = own.uniform(*lengths), 1.0 if at_end else own.uniform(0.25, 0.75)
    direction = _unit(own)
    start = pose[:3, 3] - fraction * length * direction
    end = start + length * direction
    rot = pose[:3, :3]
    ends = np.stack([vector_to_pose(_vector(p, rot)) for p in (start, end)])
    if not _inside(np.stack([start, end]), box) or not _reachable(robot, ends):
        return None
    return _line(start, end, rot, ""), float(fraction * length)


def singular_lines(
    rng: np.random.Generator, count: int, table: dict[str, Any], robot: KR5
) -> list[Definition]:
    """Lines of `length` [m] through a pose with theta5 within 1 mrad of 0 (a wrist singularity), at a
    random quarter to three quarters along, its orientation held; with a `box`, both ends in it. The
    definition's `singular_at_m` is the distance from the start [m], `q_singular` the joints [rad]."""
    _known(table, {"box", "length"})
    box, lengths = _box(table), _pair(table.get("length", list(DEFAULT_LENGTH)), "length", positive=True)
    lo, hi = robot.joint_limits.T

    def draw(own: np.random.Generator) -> Definition | None:
        q = own.uniform(lo + INNER, hi - INNER)
        q[4] = own.uniform(-SINGULAR_RAD, SINGULAR_RAD)
        found = _through(robot, own, q, lengths, box, at_end=False)
        if found is None:
            return None
        return {**found[0], "singular_at_m": found[1], "q_singular": [float(v) for v in q]}

    return _labelled(draw_paths(rng, count, draw, "singular lines"), "singular_lines")


def limit_lines(rng: np.random.Generator, count: int, table: dict[str, Any], robot: KR5) -> list[Definition]:
    """Lines of `length` [m] that end where joint 1, 2, 3 or 5 is within `margin_deg` (default 3) of a
    limit, its orientation held; with a `box`, both ends in it. The definition names the `joint` (1-6),
    the `limit_margin_deg` there and `q_end` [rad]."""
    _known(table, {"box", "length", "margin_deg"})
    box, lengths = _box(table), _pair(table.get("length", list(DEFAULT_LENGTH)), "length", positive=True)
    margin = np.radians(_number(table, "margin_deg", DEFAULT_MARGIN_DEG, 0.0, 30.0))
    lo, hi = robot.joint_limits.T

    def draw(own: np.random.Generator) -> Definition | None:
        q, joint, gap = (
            own.uniform(lo + INNER, hi - INNER),
            int(own.choice(LIMIT_JOINTS)),
            own.uniform(0, margin),
        )
        q[joint] = hi[joint] - gap if own.uniform() < 0.5 else lo[joint] + gap
        found = _through(robot, own, q, lengths, box, at_end=True)
        if found is None:
            return None
        return {
            **found[0],
            "joint": joint + 1,
            "limit_margin_deg": float(np.degrees(gap)),
            "q_end": [float(v) for v in q],
        }

    return _labelled(draw_paths(rng, count, draw, "limit lines"), "limit_lines")


def task_path(value: Any, file: Path, where: str) -> dict[str, Any]:
    """The definition of a [[paths]] task file (relative to the spec `file`), read once to check it.

    Args:
        value: the task file's name, relative to the spec file
        file: the sweep's spec file
        where: where in the spec, for the error message

    Raises:
        InputError: no such file, or the task file is broken.
    """
    found = (file.parent / value).resolve() if isinstance(value, str) else None
    if found is None or not found.is_file():
        raise InputError(f"{file}: {where}: no task file {value!r}: give it relative to the spec file")
    try:
        load_path(str(found))  # a broken task file is the spec's error, not 100 failed runs
    except InputError as exc:
        raise InputError(f"{file}: {where}: {exc}") from None
    except Kr5simError:  # unreachable with KR5() (a PTP move, say): the runs are there to record it
        pass
    return {"kind": "task", "file": str(found), "label": found.stem}


def path_of(definition: dict[str, Any]) -> CartesianPath | str:
    """What `kr5sim.run` takes for a path definition: a builtin's name, a task file's path as text, or
    the line or circle at 0.25 m/s and 1 m/s^2 (a run's speed and accel retime it).

    Args:
        definition: a sweep's path definition: {"kind": builtin, task, line or circle, ...}

    Raises:
        InputError: an unknown kind.
    """
    kind = definition.get("kind")
    if kind == "builtin":
        return str(definition["name"])
    if kind == "task":
        return str(definition["file"])
    label = str(definition.get("label", kind))
    if kind == "line":
        start, end = (vector_to_pose(definition[k]) for k in ("start", "end"))
        return line(start, end, BUILD_SPEED, accel=BUILD_ACCEL, name=label)
    if kind == "circle":
        d = definition
        sweep = float(d.get("sweep", 2 * np.pi))
        return circle(
            d["center"],
            d["radius"],
            d["normal"],
            vector_to_pose(d["start"]),
            BUILD_SPEED,
            sweep,
            accel=BUILD_ACCEL,
            name=label,
        )
    raise InputError(f"a path definition's kind is builtin, task, line or circle, got {kind!r}", arg="kind")


def _labelled(paths: list[Definition], name: str) -> list[Definition]:
    return [{**p, "label": f"{name} {k}"} for k, p in enumerate(paths)]


Generator = Callable[[np.random.Generator, int, dict[str, Any], KR5], list[Definition]]
GENERATORS: dict[str, Generator] = {
    "random_lines": random_lines,
    "random_circles": random_circles,
    "singular_lines": singular_lines,
    "limit_lines": limit_lines,
}
"""A sweep's seeded random path generators by name: random_lines, random_circles, singular_lines,
limit_lines."""
