"""What a frame shows, compiled into a render copy of the scene: the desired path as thin blue
segments, the end-effector's trail coloured by its tracking error (green at 0 through yellow to red at
`err_scale` mm and above: 2 mm, or fitted to the run, `kr5sim.viz.overlay.auto_error_scale`), and the
current target on the path as a white crosshair (large enough to show around the wrist). Frames are
taken at the simulation times k / fps, not per physics step; the trail appears by raising the alpha
of its segments, so a frame costs no Python per segment. The floor and the path, which never change,
are in geom group `STATIC_GROUP` (5, hidden by MuJoCo's default options): `kr5sim.viz.frames` draws
them once per video. The text and colour bar drawn over a frame are `kr5sim.viz.overlay`'s.

Curved shapes have 12 slices instead of 28 and multisampling is off: with Mesa's software renderer
that is most of the speed-up over the scene's full quality (see `kr5sim.viz.video`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance, real
from kr5sim.errors import InputError
from kr5sim.kinematics import EE_SITE, FLANGE_IN_FRAME6, check_tool_offset, load_mjmodel, scene_xml
from kr5sim.planning import CartesianPath, Line
from kr5sim.sim import SimLog, add_obstacles, obstacles_of
from kr5sim.viz.overlay import AUTO_SCALE, check_error_scale, fit_scale
from kr5sim.viz.overlay import ERR_SCALE_MM as ERR_SCALE_MM  # the trail's colours: with the colour bar
from kr5sim.viz.overlay import error_colours as error_colours

Array = NDArray[np.float64]

DEFAULT_FPS = 30
DEFAULT_SIZE = (640, 360)
DEFAULT_CAMERA = "overview"
ARC_SEGMENTS = 96  # segments per full turn of a circle (a line is one segment)
PTP_POINTS = 24  # the desired path drawn along a PTP move: its TCP's curve in this many pieces
PATH_RADIUS = 0.002  # [m] the desired path's thickness
TRAIL_RADIUS = 0.004  # [m] the trail's
PATH_RGBA = (0.15, 0.45, 1.0, 1.0)
TOOL_RADIUS = 0.012  # [m] the rod drawn from the flange to a tool's TCP
TOOL_RGBA = (0.75, 0.75, 0.78, 1.0)
TARGET_RGBA = (1.0, 1.0, 1.0, 1.0)
TARGET_HALF = 0.12  # [m] half-length of the target crosshair's arms
MIN_FPS, MAX_FPS = 1.0, 240.0
TRAIL_SEGMENTS = 600  # a longer run draws its trail with fewer, longer segments (render cost)
STATIC_GROUP = 5  # geom group of what never moves or changes (floor, path): drawn once per video


@dataclass(frozen=True)
class Camera:
    """A named camera of the scene, or a free camera looking at `lookat` [m] from azimuth and
    elevation [deg] at `distance` [m]."""

    name: str | None = DEFAULT_CAMERA
    azimuth: float = -140.0
    elevation: float = -20.0
    distance: float = 3.0
    lookat: tuple[float, float, float] = (0.55, 0.0, 0.75)

    def __post_init__(self) -> None:
        if self.name is not None and not isinstance(self.name, str):
            raise InputError(f"a camera's name must be text or None, got {self.name!r}", arg="camera")
        for field_name in ("azimuth", "elevation", "distance"):
            object.__setattr__(self, field_name, real(getattr(self, field_name), "camera"))
        if self.distance <= 0:
            raise InputError(f"a free camera's distance must be > 0 m, got {self.distance:g}", arg="camera")
        look = self.lookat
        if not isinstance(look, tuple | list) or len(look) != 3:
            raise InputError(f"a camera's lookat must be three numbers [m], got {look!r}", arg="camera")
        object.__setattr__(self, "lookat", tuple(real(v, "camera") for v in look))

    @staticmethod
    def parse(text: str) -> Camera:
        """`NAME` or `AZ,EL,DIST,X,Y,Z` (a free camera)."""
        if not isinstance(text, str):
            raise InputError(f"must be a camera's name or AZ,EL,DIST,X,Y,Z, got {text!r}", arg="camera")
        parts = text.split(",")
        if len(parts) == 1:
            return Camera(name=text)
        try:
            az, el, dist, x, y, z = (float(p) for p in parts)
        except ValueError:
            raise InputError(
                "give a camera name or AZ,EL,DIST,X,Y,Z (six numbers)", arg="camera", value=text
            ) from None
        if not np.isfinite([az, el, dist, x, y, z]).all() or dist <= 0:
            raise InputError("numbers must be finite and the distance > 0", arg="camera", value=text)
        return Camera(None, az, el, dist, (x, y, z))


DEFAULT = Camera()


def parse_size(text: str) -> tuple[int, int]:
    """`WxH` -> (width, height)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError("give WIDTHxHEIGHT in pixels, for example 640x360", arg="size", value=text) from None
    return w, h


def parse_error_scale(text: str) -> float | str:
    """`auto` or a number of mm (the command line's `--error-scale`), checked (`check_error_scale`)."""
    try:
        value: float | str = text if text == AUTO_SCALE else float(text)
    except (TypeError, ValueError):
        value = text  # refused next, naming error_scale
    return check_error_scale(value)


def check_size(model: mujoco.MjModel, width: int, height: int) -> None:
    """Even, at least 16 pixels and inside the model's off-screen buffer (H.264 in yuv420p needs even)."""
    buf_w, buf_h = model.vis.global_.offwidth, model.vis.global_.offheight
    if width < 16 or height < 16:
        raise InputError(f"video size {width}x{height} is too small: at least 16x16", arg="size")
    if width % 2 or height % 2:
        raise InputError(
            f"video size {width}x{height}: width and height must be even (H.264, yuv420p)", arg="size"
        )
    if width > buf_w or height > buf_h:
        raise InputError(
            f"video size {width}x{height} exceeds the scene's off-screen buffer {buf_w}x{buf_h} "
            "(models/scene.xml, <global offwidth offheight>)",
            arg="size",
        )


@lru_cache(maxsize=1)
def scene_model() -> mujoco.MjModel:
    """The compiled scene, for checks before rendering (buffer size, camera names)."""
    return load_mjmodel(scene_xml())


def camera_id(model: mujoco.MjModel, name: str) -> int:
    cam_id = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name))
    if cam_id < 0:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise InputError(f"no camera named {name!r} in the scene (cameras: {', '.join(names)})", arg="camera")
    return cam_id


def check_fps(fps: float) -> float:
    """fps if 0 < fps <= MAX_FPS."""
    fps = real(fps, "fps")
    if not MIN_FPS <= fps <= MAX_FPS:
        raise InputError(f"must be {MIN_FPS:g} to {MAX_FPS:g} frames per second, got {fps:g}", arg="fps")
    return fps


def frame_times(log: SimLog, fps: float) -> Array:
    """Simulation times k / fps [s] covered by the log."""
    check_fps(fps)
    count = int(np.floor(log.t[-1] * fps + 1e-9)) + 1
    return np.arange(count) / fps


class Scene:
    """A render copy of the scene with the desired path, the trail of a run and a target marker.

    `err_scale`: the error [mm] at which the trail turns red, or "auto" (`auto_error_scale`); the
    number used is `self.err_scale`. `steps[k]`: the logged step frame k shows.
    """

    def __init__(
        self,
        log: SimLog,
        fps: float = DEFAULT_FPS,
        err_scale: float | str = ERR_SCALE_MM,
        to_end: bool = False,
    ) -> None:
        instance(log, SimLog, "log", "from kr5sim.simulate or kr5sim.run")
        self.err_scale = fit_scale([log], err_scale)
        if log.path is None:
            raise InputError(
                "this log has no path to draw: render logs that kr5sim.simulate returned", arg="log"
            )
        path = log.path
        self.times = frame_times(log, fps)
        if to_end and self.times[-1] < log.t[-1]:  # a last frame at the last logged step
            self.times = np.append(self.times, log.t[-1])
        # the logged step at (or just before) each frame time
        self.steps = np.clip(np.searchsorted(log.t, self.times + 1e-9, side="right") - 1, 0, len(log.t) - 1)
        self.log = log
        spec = mujoco.MjSpec.from_file(str(scene_xml()))
        _place_tcp(spec, log.summary)
        add_obstacles(spec, obstacles_of(path))  # the task's fixtures, drawn with the floor
        spec.visual.quality.offsamples = 0  # 2.5x faster than 2x multisampling in software
        spec.visual.quality.numslices, spec.visual.quality.numstacks = 12, 6  # capsules: fewer triangles
        world = spec.worldbody
        for i, (a, b) in enumerate(itertools.pairwise(_path_points(path))):
            _capsule(world, a, b, PATH_RADIUS, PATH_RGBA, f"path{i}")
        # one trail segment per frame, or per few frames on long runs (at most TRAIL_SEGMENTS)
        knots = np.unique(
            np.linspace(0, len(self.times) - 1, min(len(self.times), TRAIL_SEGMENTS + 1)).round()
        )
        knots = knots.astype(np.int_)
        trail = log.ee_pos[self.steps[knots]]
        colours = error_colours(log.pos_err_mm[self.steps[knots]], self.err_scale)
        for k in range(1, len(trail)):
            geom = _capsule(world, trail[k - 1], trail[k], TRAIL_RADIUS, colours[k], f"trail{k}")
            geom.rgba[3] = 0.0  # shown from frame knots[k] on
        self.shown = np.searchsorted(knots[1:], np.arange(len(self.times)), side="right")
        # the target: a white crosshair, large enough to show around the wrist it sits in
        target = world.add_body(name="target", mocap=True, pos=log.desired_pos[0])
        for axis in np.eye(3) * TARGET_HALF:
            target.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[*-axis, *axis],
                size=[0.005, 0, 0],
                rgba=TARGET_RGBA,
                contype=0,
                conaffinity=0,
            )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.trail_ids = np.array(
            [self.model.geom(f"trail{k}").id for k in range(1, len(trail))], dtype=np.int_
        )
        self.trail_alpha = 1.0
        static = self.model.geom_bodyid == 0  # the world's geoms but the trail: the floor and the path
        static[self.trail_ids] = False
        self.static_ids = np.flatnonzero(static)
        self.model.geom_group[self.static_ids] = STATIC_GROUP

    def set_frame(self, k: int) -> None:
        """Put the arm, the target and the trail at frame k."""
        step = self.steps[k]
        self.data.qpos[:] = self.log.q[step]
        self.data.mocap_pos[0] = self.log.desired_pos[step]
        if len(self.trail_ids):
            shown = self.shown[k]
            self.model.geom_rgba[self.trail_ids[:shown], 3] = self.trail_alpha
            self.model.geom_rgba[self.trail_ids[shown:], 3] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def __len__(self) -> int:
        return len(self.times)


def _place_tcp(spec: Any, summary: Any) -> None:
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
            _capsule(spec.body("link6"), face, frame6[:3, 3], TOOL_RADIUS, TOOL_RGBA, "tool_rod")
    else:
        site.pos = [0.0, 0.0, check_tool_offset(float(summary["tool_offset_m"]))]


def _path_points(path: CartesianPath) -> Array:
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


def _capsule(body: Any, a: Array, b: Array, radius: float, rgba: Any, name: str) -> Any:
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
