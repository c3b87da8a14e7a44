"""What a frame shows, compiled into a render copy of the scene: the desired path as blue dashes
(wider than the trail, which shows in their gaps), the end-effector's trail coloured by its tracking
error (green at 0 through yellow to red at `err_scale` mm and above: 2 mm, or fitted to the run,
`kr5sim.viz.overlay.auto_error_scale`), and the current target on the path as a white crosshair
(large enough to show around the wrist). Frames are taken at the simulation times k / fps, not per
physics step; the trail appears by raising the alpha of its segments, so a frame costs no Python per
segment. The floor and the path, which never change, are in geom group `STATIC_GROUP` (5, hidden by
MuJoCo's default options): `kr5sim.viz.frames` draws them once per video. The text and colour bar
drawn over a frame are `kr5sim.viz.overlay`'s.

Curved shapes have 12 slices instead of 28 and multisampling is off: with Mesa's software renderer
that is most of the speed-up over the scene's full quality (see `kr5sim.viz.video`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance, real
from kr5sim.errors import InputError
from kr5sim.kinematics import load_mjmodel, scene_xml
from kr5sim.sim import SimLog, add_obstacles, obstacles_of
from kr5sim.viz.overlay import AUTO_SCALE, check_error_scale, fit_scale
from kr5sim.viz.overlay import ERR_SCALE_MM as ERR_SCALE_MM  # the trail's colours: with the colour bar
from kr5sim.viz.overlay import error_colours as error_colours
from kr5sim.viz.scene_geoms import add_ghost, add_path, add_target, add_trail, place_tcp

Array = NDArray[np.float64]

DEFAULT_FPS = 30
"""Frames per second of simulation time of videos [1/s]."""
DEFAULT_SIZE = (640, 360)
"""Videos' and stills' (width, height) [px]."""
DEFAULT_CAMERA = "overview"
"""The scene camera videos and stills use."""
MIN_FPS, MAX_FPS = 1.0, 240.0
TRAIL_SEGMENTS = 600  # a longer run draws its trail with fewer, longer segments (render cost)
STATIC_GROUP = 5  # geom group of what never moves or changes (floor, path): drawn once per video
GHOST = "ghost"  # prefix of the compared runs' arms and trails: ghost1_..., ghost2_...
GHOST_RGB, GHOST_ALPHA = (0.55, 0.8, 1.0), 0.35  # their arms: light blue, translucent


@dataclass(frozen=True)
class Camera:
    """A named camera of the scene, or a free camera looking at `lookat` [m] from azimuth and
    elevation [deg] at `distance` [m].

    Attributes:
        name: a camera of models/scene.xml, or None: the free camera.
        azimuth: the free camera's azimuth [deg].
        elevation: its elevation [deg].
        distance: its distance from `lookat` [m].
        lookat: the point it looks at (x, y, z) [m].
    """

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
        """`NAME` or `AZ,EL,DIST,X,Y,Z` (a free camera).

        Args:
            text: a camera's name, or azimuth, elevation [deg], distance [m] and the point looked at
                [m], comma-separated

        Raises:
            InputError: neither form.
        """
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
    """`WxH` -> (width, height).

    Args:
        text: the size as WIDTHxHEIGHT [px]
    """
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError("give WIDTHxHEIGHT in pixels, for example 640x360", arg="size", value=text) from None
    return w, h


def parse_error_scale(text: str) -> float | str:
    """`auto` or a number of mm (the command line's `--error-scale`), checked (`check_error_scale`).

    Args:
        text: "auto" or the scale [mm]
    """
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
    """A render copy of the scene with the desired path, the trail of a run and a target marker, and
    the arms and trails of `ghosts` (runs of the same task compared with it) drawn translucent.

    `err_scale`: the error [mm] at which the trails turn red, or "auto" (`auto_error_scale`, over the
    run and its ghosts); the number used is `self.err_scale`. `steps[k]`: the logged step frame k
    shows (`ghost_steps[j][k]`: ghost j's). The frames cover the longest of the runs.

    Args:
        log: the run to draw
        fps: frames per second of simulated time [1/s]
        err_scale: the trails' error scale [mm], or "auto"
        to_end: a last frame at the last logged step, after the last whole frame time
        ghosts: runs of the same task drawn translucent with it

    Raises:
        InputError: a log with no path (not from `kr5sim.simulate`).
    """

    def __init__(
        self,
        log: SimLog,
        fps: float = DEFAULT_FPS,
        err_scale: float | str = ERR_SCALE_MM,
        to_end: bool = False,
        ghosts: Sequence[SimLog] = (),
    ) -> None:
        runs = [instance(r, SimLog, "log", "from kr5sim.simulate or kr5sim.run") for r in (log, *ghosts)]
        self.err_scale = fit_scale(runs, err_scale)
        if log.path is None:
            raise InputError(
                "this log has no path to draw: render logs that kr5sim.simulate returned", arg="log"
            )
        longest = max(runs, key=lambda r: float(r.t[-1]))
        self.times = frame_times(longest, fps)
        if to_end and self.times[-1] < longest.t[-1]:  # a last frame at the last logged step
            self.times = np.append(self.times, longest.t[-1])
        self.steps, *self.ghost_steps = (_steps_at(r, self.times) for r in runs)
        self.log, self.ghosts = log, tuple(runs[1:])
        spec = mujoco.MjSpec.from_file(str(scene_xml()))
        place_tcp(spec, log.summary)
        add_obstacles(spec, obstacles_of(log.path))  # the task's fixtures, drawn with the floor
        spec.visual.quality.offsamples = 0  # 2.5x faster than 2x multisampling in software
        spec.visual.quality.numslices, spec.visual.quality.numstacks = 12, 6  # capsules: fewer triangles
        add_path(spec.worldbody, log.path)
        # one trail segment per frame, or per few frames on long runs (at most TRAIL_SEGMENTS)
        count = min(len(self.times), TRAIL_SEGMENTS + 1)
        knots = np.unique(np.linspace(0, len(self.times) - 1, count).round()).astype(np.int_)
        names = ["trail", *(f"{GHOST}{j}_trail" for j in range(1, len(runs)))]
        for run, steps, name in zip(runs, (self.steps, *self.ghost_steps), names, strict=True):
            add_trail(spec.worldbody, run, steps[knots], self.err_scale, name)
        for j in range(1, len(runs)):
            add_ghost(spec, f"{GHOST}{j}_")
        self.shown = np.searchsorted(knots[1:], np.arange(len(self.times)), side="right")
        add_target(spec.worldbody, log.desired_pos[0])
        self._compile(spec, names, len(knots))

    def _compile(self, spec: Any, trails: list[str], knots: int) -> None:
        """The model and its data; the trails' geom ids; the ghosts' joints and looks; the static group."""
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.trails = [
            np.array([self.model.geom(f"{name}{k}").id for k in range(1, knots)], dtype=np.int_)
            for name in trails
        ]
        self.trail_ids = self.trails[0]
        self.trail_alpha = 1.0
        body_names = [self.model.body(b).name for b in range(self.model.nbody)]
        self.ghost_qpos = []
        for j in range(1, len(trails)):
            bodies = [b for b, name in enumerate(body_names) if name.startswith(f"{GHOST}{j}_")]
            geoms = np.flatnonzero(np.isin(self.model.geom_bodyid, bodies))
            self.model.geom_matid[geoms] = -1  # its colour is the geom's, translucent
            self.model.geom_rgba[geoms] = (*GHOST_RGB, GHOST_ALPHA)
            joints = np.flatnonzero(np.isin(self.model.jnt_bodyid, bodies))
            self.ghost_qpos.append(self.model.jnt_qposadr[joints])
        static = self.model.geom_bodyid == 0  # the world's geoms but the trails: the floor and the path
        static[np.concatenate(self.trails)] = False
        self.static_ids = np.flatnonzero(static)
        self.model.geom_group[self.static_ids] = STATIC_GROUP

    def set_frame(self, k: int) -> None:
        """Put the arms, the target and the trails at frame k.

        Args:
            k: the frame's index
        """
        step = self.steps[k]
        self.data.qpos[:6] = self.log.q[step]
        for ghost, steps, qpos in zip(self.ghosts, self.ghost_steps, self.ghost_qpos, strict=True):
            self.data.qpos[qpos] = ghost.q[steps[k]]
        self.data.mocap_pos[0] = self.log.desired_pos[step]
        shown = self.shown[k]
        for ids in self.trails:
            self.model.geom_rgba[ids[:shown], 3] = self.trail_alpha
            self.model.geom_rgba[ids[shown:], 3] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def __len__(self) -> int:
        return len(self.times)


def _steps_at(log: SimLog, times: Array) -> NDArray[np.int_]:
    """The logged step at (or just before) each of the times [s]; the last one after the log's end."""
    steps: NDArray[np.int_] = np.searchsorted(log.t, times + 1e-9, side="right") - 1
    return np.clip(steps, 0, len(log.t) - 1)
