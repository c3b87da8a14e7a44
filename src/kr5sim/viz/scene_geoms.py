"""The geoms a render scene adds to the MJCF scene (`kr5sim.viz.scene`): the desired path (dashed,
wider than the trail: the trail shows in its gaps and never hides it), a run's trail, the target
crosshair, a tool's rod, and other copies of the arm for comparisons. Every one is visual only (no
contacts, no mass).
"""

from __future__ import annotations

import itertools
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.kinematics import EE_SITE, FLANGE_IN_FRAME6, check_tool_offset, robot_xml
from kr5sim.planning import CartesianPath, Line
from kr5sim.sim import SimLog
from kr5sim.viz.overlay import error_colours

Array = NDArray[np.float64]

ARC_SEGMENTS = 96  # segments per full turn of a circle (a line is one segment)
PTP_POINTS = 24  # the desired path drawn along a PTP move: its TCP's curve in this many pieces
PATH_RADIUS = 0.008  # [m] the desired path's: about 3 px wide at the overview camera at 640x360
PATH_DASH, PATH_GAP = 0.03, 0.04  # [m] its dashes and gaps, axis to axis (the caps add a radius each side)
TRAIL_RADIUS = 0.005  # [m] the trail's: inside the path's dashes, seen in their gaps
PATH_RGBA = (0.15, 0.45, 1.0, 1.0)
TOOL_RADIUS = 0.012  # [m] the rod drawn from the flange to a tool's TCP
TOOL_RGBA = (0.75, 0.75, 0.78, 1.0)
TARGET_RGBA = (1.0, 1.0, 1.0, 1.0)
TARGET_HALF = 0.12  # [m] half-length of the target crosshair's arms


def place_tcp(spec: Any, summary: Any) -> None:
    """Put the `ee` site at the run's TCP (the summary's tool, frame 6 to TCP, else its b6); a tool off
    the flange is drawn as a rod from the flange face to its TCP."""
    site, tool = spec.site(EE_SITE), summary.get("tool")
    if isinstance(tool, dict) and tool.get("frame6") is not None:
        frame6 = np.array(tool["frame6"], dtype=np.float64)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(frame6[:3, :3]).ravel())
        site.pos, site.quat = frame6[:3, 3].tolist(), quat.tolist()
        if tool.get("b6_m") is None:
            face = FLANGE_IN_FRAME6[:3, 3]
            capsule(spec.body("link6"), face, frame6[:3, 3], TOOL_RADIUS, TOOL_RGBA, "tool_rod")
    else:
        site.pos = [0.0, 0.0, check_tool_offset(float(summary["tool_offset_m"]))]


def path_points(path: CartesianPath) -> Array:
    """Points along the path: the ends of each line, every 2 pi / ARC_SEGMENTS along each circle, and
    PTP_POINTS along a PTP move's TCP curve."""
    offsets = np.concatenate([[0.0], np.cumsum(path.lengths)])
    s = [np.array([0.0])]
    for k, segment in enumerate(path.segments):
        if isinstance(segment, Line):
            count = 1
        elif getattr(segment, "timed", False):
            count = PTP_POINTS
        else:
            count = max(4, int(np.ceil(abs(segment.sweep) / (2 * np.pi) * ARC_SEGMENTS)))
        s.append(offsets[k] + np.linspace(0.0, segment.length, count + 1)[1:])
    points: Array = path.evaluate(np.concatenate(s))[0][:, :3, 3]
    return points


def dashes(points: Array, dash: float = PATH_DASH, gap: float = PATH_GAP) -> list[tuple[Array, Array]]:
    """The pieces (a, b) [m] of the polyline `points` drawn dashed: dashes of about `dash` [m] with gaps
    of about `gap` [m] between, stretched so that the first starts at the start and the last ends at
    the end (a polyline shorter than a dash is one dash; one of no length, a piece from a point to
    itself)."""
    points = np.asarray(points, dtype=np.float64)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9])
    points = points[keep]
    at = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    total = float(at[-1])
    if total <= 0.0:
        return [(points[0], points[0])]
    count = max(1, round((total + gap) / (dash + gap)))
    stretch = total / (count * dash + (count - 1) * gap)
    pieces = []
    for k in range(count):
        start = k * (dash + gap) * stretch
        end = min(start + dash * stretch, total)
        marks = np.concatenate([[start], at[(at > start) & (at < end)], [end]])
        corners = np.stack([np.interp(marks, at, points[:, i]) for i in range(3)], axis=1)
        pieces += list(itertools.pairwise(corners))
    return pieces


def add_path(world: Any, path: CartesianPath) -> None:
    """The desired path: dashed capsules `path0`, `path1`, ... (`dashes` of `path_points`)."""
    for i, (a, b) in enumerate(dashes(path_points(path))):
        capsule(world, a, b, PATH_RADIUS, PATH_RGBA, f"path{i}")


def capsule(body: Any, a: Array, b: Array, radius: float, rgba: Any, name: str) -> Any:
    """A thin capsule from a to b [m] (a sphere at a where they meet: the arm at rest)."""
    if np.linalg.norm(np.asarray(b) - np.asarray(a)) < 1e-6:
        shape: dict[str, Any] = {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "pos": list(a)}
    else:
        shape = {"type": mujoco.mjtGeom.mjGEOM_CAPSULE, "fromto": [*a, *b]}
    return body.add_geom(
        name=name,
        **shape,
        size=[radius, 0, 0],
        rgba=list(rgba),
        contype=0,
        conaffinity=0,
        group=0,
        mass=0,
    )


def add_trail(world: Any, log: SimLog, steps: NDArray[np.int_], err_scale: float, name: str) -> None:
    """The trail through the end-effector's positions at `steps`, segments `name`1, `name`2, ...
    coloured by the error at their ends and hidden (alpha 0) until their frame comes."""
    trail, colours = log.ee_pos[steps], error_colours(log.pos_err_mm[steps], err_scale)
    for k in range(1, len(trail)):
        geom = capsule(world, trail[k - 1], trail[k], TRAIL_RADIUS, colours[k], f"{name}{k}")
        geom.rgba[3] = 0.0


def add_target(world: Any, position: Array) -> None:
    """The target: a white crosshair (a mocap body), large enough to show around the wrist it sits in."""
    target = world.add_body(name="target", mocap=True, pos=position)
    for axis in np.eye(3) * TARGET_HALF:
        target.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*-axis, *axis],
            size=[0.005, 0, 0],
            rgba=TARGET_RGBA,
            contype=0,
            conaffinity=0,
        )


def add_ghost(spec: Any, prefix: str) -> None:
    """Another copy of the arm (its bodies, geoms and joints named `prefix`...) on the same base (its
    keyframe comes along as `prefix`home, unused)."""
    robot = mujoco.MjSpec.from_file(str(robot_xml()))
    spec.worldbody.add_frame().attach_body(robot.body("base"), prefix, "")
