"""Collision checking with MuJoCo's own collision detection: the arm's collision geoms (class
"collision") against the floor, box / cylinder / sphere obstacles and each other.

`CollisionChecker.check` puts the arm at each sample, runs `mj_kinematics` and asks
`mj_geomDistance` for every checked pair's signed distance [m] (negative: penetration depth), capped
at `distmax`. Checked pairs: every moving collision geom against every world geom (floor, obstacles),
the fixed base against the obstacles, and the self-collision pairs `mj_collision` itself considers
(bodies neither welded together nor excluded by the MJCF's <exclude>, MuJoCo's parent filter).
Names are readable: a link's body name, "floor", "obstacle:<name>".
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import real
from kr5sim.errors import InputError
from kr5sim.geometry import as_array, check_rotation
from kr5sim.kinematics import EE_SITE, FLANGE_IN_FRAME6, scene_xml
from kr5sim.planning import OBSTACLE_SHAPES

Array = NDArray[np.float64]

SHAPES = OBSTACLE_SHAPES  # how many sizes each shape takes [m] (the task files' table)
_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}
OBSTACLE_PREFIX = "obstacle:"
OBSTACLE_GROUP = 1  # visible by default (MuJoCo shows groups 0-2); the arm's visual geoms are group 2
OBSTACLE_RGBA = (0.45, 0.5, 0.55, 0.5)  # muted grey-blue, half transparent
COLLIDES = 1  # contype and conaffinity of the MJCF's class "collision" (and of the floor)
DISTMAX = 0.5  # [m] pairs further apart report this distance
TOOL_GEOM = "tool"  # the tool's stand-in capsule on link 6 (a tool beyond the flange)
TOOL_RADIUS = 0.015  # [m] its radius: a torch's neck, a gripper's finger
TOOL_MIN_M = 0.01  # [m] a TCP closer than this to the flange's centre has no tool to check


@dataclass(frozen=True)
class Obstacle:
    """A fixed obstacle: `shape` "box" (size: half sizes x, y, z), "cylinder" (radius, half height along
    its z) or "sphere" (radius), all [m]; `pose` (4, 4) its frame in the base frame [m]. Stored as
    tuples (hashable); `matrix` gives the pose as an array.

    Attributes:
        name: its name (the geom is `obstacle:<name>`).
        shape: "box", "cylinder" or "sphere".
        size: the half sizes or radius (and half height) [m].
        pose: its frame in the base frame (4, 4) [m].
    """

    name: str
    shape: str
    size: Any
    pose: Any = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip() or "/" in self.name:
            raise InputError(f"must be a non-empty text without '/', got {self.name!r}", arg="name")
        if not isinstance(self.shape, str) or self.shape not in SHAPES:
            raise InputError(f"must be one of {', '.join(SHAPES)}, got {self.shape!r}", arg="shape")
        count = SHAPES[self.shape]
        size = as_array(self.size, (count,), f"the {self.shape}'s size")
        if size.ndim != 1 or (size <= 0).any():
            raise InputError(
                f"a {self.shape} takes {count} positive sizes [m], got {np.asarray(self.size).tolist()}",
                arg="size",
            )
        pose = as_array(self.pose, (4, 4), "obstacle pose")
        if pose.ndim != 2 or np.abs(pose[3] - [0, 0, 0, 1]).max() > 1e-9:
            raise InputError("must be one (4, 4) homogeneous transform, last row 0 0 0 1", arg="pose")
        try:
            check_rotation(pose[:3, :3], "the pose's rotation")
        except InputError as exc:
            raise InputError(exc.message, arg="pose") from None
        object.__setattr__(self, "size", tuple(float(s) for s in size))
        object.__setattr__(self, "pose", tuple(tuple(float(x) for x in row) for row in pose))

    @property
    def matrix(self) -> Array:
        """The pose (4, 4) in the base frame [m]."""
        return np.array(self.pose, dtype=np.float64)


def obstacles_of(path: Any) -> tuple[Obstacle, ...]:
    """The obstacles a path's task file declares (`CartesianPath.obstacles`), or none.

    Args:
        path: a `CartesianPath` (anything without `obstacles` has none)
    """
    tables = getattr(path, "obstacles", ()) or ()
    return tuple(Obstacle(t["name"], t["shape"], t["size"], t["pose"]) for t in tables)


def collision_scene(tool_frame6: ArrayLike | None, obstacles: Sequence[Obstacle] = ()) -> mujoco.MjModel:
    """The scene with the `ee` site at the TCP (`Tool.frame6` (4, 4) [m], None: frame 6) and each
    obstacle a world geom `obstacle:<name>` colliding with the arm (cached: do not modify it).

    Args:
        tool_frame6: the TCP in frame 6 (4, 4) [m]; None: frame 6
        obstacles: the obstacles (names must differ)
    """
    tool = None if tool_frame6 is None else as_array(tool_frame6, (4, 4), "tool_frame6")
    key = None if tool is None else tuple(float(x) for x in tool.ravel())
    obstacles = tuple(obstacles)
    for obstacle in obstacles:
        if not isinstance(obstacle, Obstacle):
            raise InputError(f"must hold Obstacle objects, got {type(obstacle).__name__}", arg="obstacles")
    names = [o.name for o in obstacles]
    if len(set(names)) != len(names):
        raise InputError(f"obstacle names must differ, got {names}", arg="obstacles")
    return _compiled(key, obstacles)


@functools.lru_cache(maxsize=16)
def _compiled(tool: tuple[float, ...] | None, obstacles: tuple[Obstacle, ...]) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(scene_xml()))
    if tool is not None:
        frame = np.reshape(tool, (4, 4))
        site = spec.site(EE_SITE)
        site.pos = frame[:3, 3].tolist()
        site.quat = _quat(frame[:3, :3]).tolist()
        _add_tool(spec, frame)
    add_obstacles(spec, obstacles)
    return spec.compile()


def _add_tool(spec: Any, frame6: Array) -> None:
    """A tool reaching beyond the flange as a collision capsule on link 6, from the flange's centre to
    the TCP, `TOOL_RADIUS` thick (the tool library has no shapes: a stand-in, not its geometry)."""
    flange, tcp = FLANGE_IN_FRAME6[:3, 3], frame6[:3, 3]
    if np.linalg.norm(tcp - flange) < TOOL_MIN_M or tcp[2] <= flange[2]:
        return
    spec.body("link6").add_geom(
        name=TOOL_GEOM,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[*flange.tolist(), *tcp.tolist()],
        size=[TOOL_RADIUS, 0.0, 0.0],
        contype=COLLIDES,
        conaffinity=COLLIDES,
        group=3,
    )


def add_obstacles(spec: Any, obstacles: Sequence[Obstacle]) -> None:
    """Each obstacle as a world geom `obstacle:<name>` of an MjSpec, colliding with the arm and drawn.

    Args:
        spec: the scene's `mujoco.MjSpec`
        obstacles: the obstacles
    """
    for obstacle in obstacles:
        pose = obstacle.matrix
        size = [*obstacle.size, 0.0, 0.0][:3]
        spec.worldbody.add_geom(
            name=OBSTACLE_PREFIX + obstacle.name,
            type=_GEOM_TYPES[obstacle.shape],
            size=size,
            pos=pose[:3, 3].tolist(),
            quat=_quat(pose[:3, :3]).tolist(),
            contype=COLLIDES,
            conaffinity=COLLIDES,
            group=OBSTACLE_GROUP,
            rgba=list(OBSTACLE_RGBA),
        )


def _quat(rot: Array) -> Array:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=np.float64).ravel())
    return quat


def label(model: mujoco.MjModel, geom: int) -> str:
    """A geom's readable name: its body's for the arm, its own for the world's (floor, obstacles)."""
    body = int(model.geom_bodyid[geom])
    if body == 0 or model.geom(geom).name == TOOL_GEOM:
        return model.geom(geom).name or f"geom{geom}"
    return str(model.body(body).name)


def _ordered(model: mujoco.MjModel, g1: int, g2: int) -> tuple[int, int]:
    """The pair with the more distal body first (the arm before the world, link5 before link1)."""
    return (g1, g2) if model.geom_bodyid[g1] >= model.geom_bodyid[g2] else (g2, g1)


def checked_pairs(model: mujoco.MjModel) -> list[tuple[int, int]]:
    """The geom pairs a `CollisionChecker` checks, distal body first (see the module's docstring)."""
    m = model
    coll = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
    excluded = {int(s) for s in m.exclude_signature}
    filter_parent = not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
    pairs = []
    for i, g1 in enumerate(coll):
        for g2 in coll[i + 1 :]:
            if not (
                m.geom_contype[g1] & m.geom_conaffinity[g2] or m.geom_contype[g2] & m.geom_conaffinity[g1]
            ):
                continue
            b1, b2 = sorted((int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])))
            w1, w2 = int(m.body_weldid[b1]), int(m.body_weldid[b2])
            if b1 == 0:  # a world geom: against what moves; obstacles also against the fixed base
                if w2 != 0 or (b2 != 0 and OBSTACLE_PREFIX in label(m, g1) + label(m, g2)):
                    pairs.append(_ordered(m, g1, g2))
                continue
            if w1 == w2 or (b1 << 16) + b2 in excluded:
                continue
            p1, p2 = (int(m.body_weldid[m.body_parentid[w]]) for w in (w1, w2))
            if filter_parent and w1 and w2 and (w1 == p2 or w2 == p1):
                continue
            pairs.append(_ordered(m, g1, g2))
    return pairs


@dataclass(frozen=True)
class CollisionReport:
    """Per sample (n): `distance` the smallest signed distance over the checked pairs [m] (negative:
    penetration depth; at most `distmax`), `pair` its names ("link5/floor"), `colliding` distance <
    margin. `distances` (n, P) every pair's, `pairs` (P,) their names, `margin` [m].

    Attributes:
        distance: (n,) the smallest signed distance over the checked pairs [m]; negative: penetration.
        pair: (n,) its pair's names ("link5/floor").
        colliding: (n,) distance < margin.
        distances: (n, P) every pair's distance [m].
        pairs: (P,) the pairs' names.
        margin: the clearance margin [m].
    """

    distance: Array
    pair: NDArray[np.str_]
    colliding: NDArray[np.bool_]
    distances: Array
    pairs: tuple[str, ...]
    margin: float


class CollisionChecker:
    """Signed distances of the arm's collision geoms to the floor, the obstacles and each other.
    Owns one MjData: not for concurrent use from several threads.

    Args:
        tool_frame6: the TCP in frame 6 (4, 4) [m] (the tool's capsule ends there); None: frame 6
        obstacles: the obstacles
        margin: the clearance margin [m], >= 0
        distmax: the largest distance measured [m], > margin
    """

    def __init__(
        self,
        tool_frame6: ArrayLike | None = None,
        obstacles: Sequence[Obstacle] = (),
        margin: float = 0.0,
        distmax: float = DISTMAX,
    ) -> None:
        self.margin = real(margin, "margin")
        if self.margin < 0:
            raise InputError(f"must be >= 0 [m], got {self.margin:g}", arg="margin")
        self.distmax = real(distmax, "distmax", positive=True)
        if self.distmax <= self.margin:
            raise InputError(f"must exceed the margin {self.margin:g} m, got {distmax:g}", arg="distmax")
        self.model = collision_scene(tool_frame6, obstacles)
        self.data = mujoco.MjData(self.model)
        self.geom_pairs = checked_pairs(self.model)
        self.pairs = tuple(f"{label(self.model, a)}/{label(self.model, b)}" for a, b in self.geom_pairs)

    def check(self, q: ArrayLike) -> CollisionReport:
        """Check joint angles q (n, 6) or (6,) [rad].

        Args:
            q: joint angles (n, 6) or (6,) [rad]
        """
        qs = as_array(q, (6,), "joint angles q").reshape(-1, 6)
        m, d, distmax = self.model, self.data, self.distmax
        out = np.empty((len(qs), len(self.geom_pairs)))
        for k, qk in enumerate(qs):
            d.qpos[:] = qk
            mujoco.mj_kinematics(m, d)
            out[k] = [mujoco.mj_geomDistance(m, d, a, b, distmax, None) for a, b in self.geom_pairs]
        np.minimum(out, distmax, out=out)  # MuJoCo 3.3's convex pairs report 1e10 beyond distmax
        closest = out.argmin(axis=1) if self.pairs else np.zeros(len(qs), dtype=np.int_)
        distance = out[np.arange(len(qs)), closest] if self.pairs else np.full(len(qs), distmax)
        names = np.array(self.pairs or ("none",))[closest]
        return CollisionReport(distance, names, distance < self.margin, out, self.pairs, self.margin)


def first_collision(report: CollisionReport) -> int | None:
    """The index of the first colliding sample, or None.

    Args:
        report: a `CollisionReport`
    """
    hits = np.flatnonzero(report.colliding)
    return int(hits[0]) if hits.size else None


def describe(report: CollisionReport, k: int, t: float | None = None) -> str:
    """Sample k in words: "sample 12 (t = 0.480 s): link5 hits floor, depth 3.2 mm".

    Args:
        report: a `CollisionReport`
        k: the sample
        t: its time [s], or None
    """
    where = f"sample {k}" + ("" if t is None else f" (t = {t:.3f} s)")
    a, _, b = str(report.pair[k]).partition("/")
    dist = float(report.distance[k])
    if dist < 0:
        return f"{where}: {a} hits {b}, depth {-1e3 * dist:.1f} mm"
    if report.colliding[k]:
        return (
            f"{where}: {a} is {1e3 * dist:.1f} mm from {b}, inside the margin of {1e3 * report.margin:g} mm"
        )
    return f"{where}: clear, closest {a} to {b} at {1e3 * dist:.1f} mm"


def contacts(model: mujoco.MjModel, data: mujoco.MjData) -> list[tuple[str, str, float, float]]:
    """The active contacts of `data` after a step: (name1, name2, depth [m], normal force [N]), the
    distal body first; depth > 0 is penetration.

    Args:
        model: the scene
        data: its data after a step
    """
    out = []
    force = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        g1, g2 = _ordered(model, int(contact.geom1), int(contact.geom2))
        mujoco.mj_contactForce(model, data, i, force)
        out.append((label(model, g1), label(model, g2), -float(contact.dist), float(force[0])))
    return out
