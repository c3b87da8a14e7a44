"""A live viewer: a run played in MuJoCo's interactive viewer (`mujoco.viewer`, GLFW) at real time
times `playback`, drawn as the videos draw it (the desired path, the end-effector's trail coloured by
its error, the target: `kr5sim.viz.scene.Scene`), or the arm at a pose.

Keys (besides MuJoCo's own: mouse to move the camera, Tab and Shift-Tab for its panels):
Space pauses and resumes, Right and Left step one frame when paused, Backspace restarts.

mujoco reads MUJOCO_GL once, on import, and kr5sim chooses an off-screen backend (`kr5sim.viz.gl`)
before that; so unless this process was started with MUJOCO_GL=glfw, `view` plays in a fresh Python
process started with MUJOCO_GL=glfw (the run, simulated here, is handed over in a private temporary
folder) and waits for it. Without a display, or when GLFW cannot open a window on it, it raises
RenderError in one line. MuJoCo's viewer draws its first frames from its default camera, before
`launch_passive` returns and the camera asked for is set.

The camera starts where it is asked (a free camera `AZ,EL,DIST,X,Y,Z`), or, for a scene camera (the
default `overview`), looking the way that camera looks from where the whole arm, over every frame
of the run, and the path fit in the window (`framing`, `_view_point`), whatever the task and the
window's shape.

The GLFW child dies with the process that started it (Linux: PR_SET_PDEATHSIG; elsewhere, and as a
second check, it watches its parent's pid every frame): a killed `kr5sim view` leaves no window.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim import processes
from kr5sim.checks import instance, real
from kr5sim.errors import InputError, Kr5simError, RenderError
from kr5sim.sim import SimLog
from kr5sim.viz import gl as _gl
from kr5sim.viz.scene import DEFAULT, Camera

FPS = 60.0  # frames per second of simulation time the run is cut into (its trail has a segment per frame)
FRAME_S = 1.0 / 60  # [s] wall time between two updates of the window
MAX_PLAYBACK = 100.0
"""The fastest `view` plays, times real time [-]."""
SPACE, RIGHT, LEFT, BACKSPACE = 32, 262, 263, 259  # GLFW key codes
KEYS = "Space pauses and resumes, Right and Left step one frame when paused, Backspace restarts"
"""The viewer's keys, in words."""
NO_DISPLAY = "use kr5sim run --video (kr5sim.write_video) instead, or run under xvfb-run"
FIT_MARGIN = 0.9  # the framed arm and path fill at most this share of the window's half-angles
FIT_FRAMES = 120  # frames of a run whose arm poses are framed (spread over the run, the last included)
DEFAULT_ASPECT = 4 / 3  # width / height framed when the window's is not known


@dataclass(frozen=True)
class Request:
    """What to show: a run (`log`) or a pose (`q` [rad]), and how."""

    log: SimLog | None
    q: tuple[float, ...] | None
    playback: float
    loop: bool
    exit_after: float | None
    camera: Camera
    parent: int | None = None  # the pid of the process that waits for this one (the GLFW child's)


def view(
    log: SimLog | None = None,
    q: ArrayLike | None = None,
    playback: float = 1.0,
    loop: bool = False,
    exit_after: float | None = None,
    camera: Camera = DEFAULT,
) -> float:
    """Show a run (from kr5sim.simulate or kr5sim.run) in MuJoCo's viewer at `playback` x real time,
    or the arm at joint angles `q` [rad] (default: all zero) when no log is given; returns the wall
    time [s] the window was open. Blocks until the window is closed, or for `exit_after` [s].

    Args:
        log: the run to show, or None: the arm at `q`.
        q: joint angles (6,) [rad] to show without a log; None: all zero.
        playback: the speed, times real time [-].
        loop: start again at the end (else the last frame stays).
        exit_after: close the window after this wall time [s]; None: when the user closes it.
        camera: where the free camera starts (a scene camera's name: from where it looks).
    """
    request = _request(log, q, playback, loop, exit_after, camera)
    check_display()
    if _gl.backend() == "glfw":
        return play(request)
    return _play_in_child(request)


def _request(log: Any, q: Any, playback: Any, loop: Any, exit_after: Any, camera: Any) -> Request:
    if log is not None:
        instance(log, SimLog, "log", "from kr5sim.simulate or kr5sim.run")
        if q is not None:
            raise InputError("give a log or joint angles q, not both", arg="q")
    pose = None
    if log is None:
        values = np.zeros(6) if q is None else np.asarray(q, dtype=np.float64)
        if values.shape != (6,) or not np.isfinite(values).all():
            raise InputError(f"must be six finite joint angles [rad], got {q!r}", arg="q")
        pose = tuple(float(v) for v in values)
    playback = real(playback, "playback", positive=True)
    if playback > MAX_PLAYBACK:
        raise InputError(f"must be at most {MAX_PLAYBACK:g} x real time, got {playback:g}", arg="playback")
    if exit_after is not None and real(exit_after, "exit_after") < 0:
        raise InputError(f"must be >= 0 s, got {exit_after:g}", arg="exit_after")
    instance(camera, Camera, "camera")
    wait = None if exit_after is None else float(exit_after)
    return Request(log, pose, playback, bool(loop), wait, camera)


def check_display() -> None:
    """RenderError unless this process has a display to open a window on (DISPLAY or WAYLAND_DISPLAY)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RenderError(f"the viewer needs a display (DISPLAY is not set): {NO_DISPLAY}")


def _play_in_child(request: Request) -> float:
    """`play` in a new Python process with MUJOCO_GL=glfw; its error, if any, raised here."""
    with tempfile.TemporaryDirectory(prefix="kr5sim-view-") as folder:
        asked, answer, errors = (Path(folder) / name for name in ("request.pickle", "result.json", "stderr"))
        asked.write_bytes(pickle.dumps(replace(request, parent=os.getpid())))
        env = {**os.environ, "MUJOCO_GL": "glfw"}
        env.pop("PYOPENGL_PLATFORM", None)  # set for EGL by kr5sim.viz.gl; PyOpenGL's own choice here
        command = [sys.executable, "-m", "kr5sim.viz.viewer", str(asked), str(answer)]
        with errors.open("w") as err:  # GLFW's and Mesa's chatter; its last line if the child fails
            done = subprocess.run(command, env=env, stdin=subprocess.DEVNULL, stderr=err, check=False)
        result = json.loads(answer.read_text()) if answer.exists() else {}
        if "error" in result:
            raise RenderError(result["error"])
        if done.returncode == 130:
            raise KeyboardInterrupt
        if done.returncode or "seconds" not in result:
            last = (errors.read_text(errors="replace").strip().splitlines() or ["no message"])[-1]
            code = done.returncode
            how = (
                f"was killed by {signal.Signals(-code).name}"
                if code < 0
                else f"stopped with exit code {code}"
            )
            raise RenderError(f"the viewer {how} ({last.strip()})")
        return float(result["seconds"])


def child_main(argv: list[str]) -> int:
    """`python -m kr5sim.viz.viewer REQUEST RESULT`: play the pickled request, write
    {"seconds": s} or {"error": message} to RESULT; exit code 0, 2 (error), 130 (interrupted) or 143
    (the parent ended: `die_with_parent`)."""
    asked, answer = Path(argv[0]), Path(argv[1])
    parent = None
    try:
        request = pickle.loads(asked.read_bytes())  # written by _play_in_child into a private folder
        parent = request.parent
        if not die_with_parent(parent):
            raise _ParentGone
        answer.write_text(json.dumps({"seconds": play(request)}))
        return 0
    except _ParentGone:
        if parent is not None and os.getppid() != parent:  # its folder: the parent cannot remove it now
            shutil.rmtree(asked.parent, ignore_errors=True)
        return 143
    except Kr5simError as exc:
        answer.write_text(json.dumps({"error": str(exc)}))
        return 2
    except KeyboardInterrupt:
        return 130


class _ParentGone(Exception):
    """The process that started this one has ended (`die_with_parent`)."""


def die_with_parent(parent: int | None) -> bool:
    """Make this process end when `parent` (its parent's pid, None: do nothing) ends: on Linux the
    kernel sends it SIGTERM (PR_SET_PDEATHSIG, through libc's prctl), which raises `_ParentGone` here
    so that the window is closed on the way out; `play` also checks the pid every frame. False if the
    parent has ended already."""
    if parent is None:
        return True
    signal.signal(signal.SIGTERM, _parent_gone)
    return processes.die_with_parent(parent, signal.SIGTERM)  # it may have ended before


def _parent_gone(signum: int, frame: Any) -> None:
    raise _ParentGone


class Player:
    """The frame to show: simulation time runs at `playback` x wall time, unless paused; keys pause,
    step and restart (`press`)."""

    def __init__(self, count: int, fps: float, playback: float, loop: bool) -> None:
        self.count, self.fps, self.playback, self.loop = count, fps, playback, loop
        self.t = 0.0  # [s] the simulation time shown
        self.paused = False

    @property
    def frame(self) -> int:
        return min(math.floor(self.t * self.fps + 1e-9), self.count - 1)

    def press(self, key: int) -> None:
        """A key: Space, Right, Left or Backspace (GLFW codes); others do nothing."""
        if key == SPACE:
            self.paused = not self.paused
        elif key in (RIGHT, LEFT) and self.paused:
            step = 1 if key == RIGHT else -1
            self.t = min(max(self.frame + step, 0), self.count - 1) / self.fps
        elif key == BACKSPACE:
            self.t = 0.0

    def advance(self, wall_s: float) -> int:
        """Let `wall_s` [s] pass; returns the frame to show."""
        if not self.paused:
            self.t += wall_s * self.playback
        if self.t * self.fps >= self.count:  # past the last frame's slot
            self.t = self.t % (self.count / self.fps) if self.loop else (self.count - 1) / self.fps
        return self.frame


def play(request: Request) -> float:
    """Show `request` in MuJoCo's passive viewer in this process (MUJOCO_GL must be glfw); returns the
    wall time [s] the window was open."""
    import mujoco
    import mujoco.viewer

    _check_window()
    model, data, count, show = _content(request)
    points = framing(model, data, count, show)
    keys: queue.SimpleQueue[int] = queue.SimpleQueue()
    before = set(threading.enumerate())
    handle = mujoco.viewer.launch_passive(
        model, data, key_callback=keys.put, show_left_ui=False, show_right_ui=False
    )
    viewer_threads = [t for t in threading.enumerate() if t not in before]
    start = last = time.monotonic()
    try:
        with handle.lock():
            framed = _start_camera(handle, model, request.camera, points)
        player = Player(count, FPS, request.playback, request.loop)
        while handle.is_running():
            now = time.monotonic()
            if request.exit_after is not None and now - start >= request.exit_after:
                break
            if request.parent is not None and os.getppid() != request.parent:
                raise _ParentGone
            while not keys.empty():
                player.press(keys.get())
            frame = player.advance(now - last)
            last = now
            with handle.lock():
                if not framed:  # the window's size was not known yet: frame for it once it is
                    framed = _start_camera(handle, model, request.camera, points)
                show(frame)
            handle.sync()
            time.sleep(FRAME_S)
    finally:
        handle.close()
        for thread in viewer_threads:  # the render thread: GLFW must not end under it
            thread.join(timeout=10)
    return time.monotonic() - start


def _start_camera(handle: Any, model: Any, camera: Camera, points: NDArray[np.float64]) -> bool:
    """Put the viewer's camera where `_view_point` says for the window's shape (`DEFAULT_ASPECT` while
    its size is not known); whether it was known."""
    import mujoco

    port = handle.viewport
    known = port is not None and port.width > 0 and port.height > 0
    point = _view_point(model, camera, points, port.width / port.height if known else DEFAULT_ASPECT)
    cam = handle.cam
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth, cam.elevation, cam.distance = point[:3]
    cam.lookat[:] = point[3]
    return bool(known)


def _content(request: Request) -> tuple[Any, Any, int, Any]:
    """The model and data to show, the number of frames and a function that puts frame k in the data."""
    import mujoco

    if request.log is not None:
        from kr5sim.viz.scene import Scene

        scene = Scene(request.log, FPS, to_end=True)
        scene.model.geom_group[scene.static_ids] = 0  # the floor and the path, in MuJoCo's shown groups
        return scene.model, scene.data, len(scene), scene.set_frame
    from kr5sim.kinematics import load_mjmodel, scene_xml

    model = load_mjmodel(scene_xml())
    data = mujoco.MjData(model)
    data.qpos[:6] = request.q

    def show(k: int) -> None:
        mujoco.mj_forward(model, data)

    return model, data, 1, show


ViewPoint = tuple[float, float, float, Any]  # azimuth, elevation [deg], distance [m], lookat (3,) [m]


def framing(model: Any, data: Any, count: int, show: Any) -> NDArray[np.float64]:
    """The points (n, 3) [m] the start camera frames: the corners of the bounding boxes of every geom
    drawn but the floor (the arm, the path, the target, a task's fixtures) at `FIT_FRAMES` frames
    spread over the `count` frames `show` puts into `data` (it is left at frame 0)."""
    import mujoco

    shown = (model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE) & (model.geom_group < 3)
    geoms = np.flatnonzero(shown)
    centre, half = model.geom_aabb[geoms, :3], model.geom_aabb[geoms, 3:]
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
    corners = centre[:, None, :] + signs[None, :, :] * half[:, None, :]  # (geoms, 8, 3) in each geom
    out = []
    for k in np.unique(np.linspace(0, count - 1, min(count, FIT_FRAMES)).round().astype(np.int_)):
        show(int(k))
        rot = data.geom_xmat[geoms].reshape(-1, 3, 3)
        out.append(
            np.einsum("gij,gcj->gci", rot, corners).reshape(-1, 3) + np.repeat(data.geom_xpos[geoms], 8, 0)
        )
    show(0)
    return np.concatenate(out)


def _view_point(
    model: Any, camera: Camera, points: NDArray[np.float64] | None = None, aspect: float = DEFAULT_ASPECT
) -> ViewPoint:
    """A free camera's view: `camera` as given; or looking the way a named one looks: from where it
    is if `points` is None, else from where all `points` [m] fit in a window `aspect` (width / height)
    wide, within `FIT_MARGIN` of its edges, centred."""
    if camera.name is None:
        return camera.azimuth, camera.elevation, camera.distance, np.asarray(camera.lookat)
    from kr5sim.viz.scene import camera_id

    cam_id = camera_id(model, camera.name)
    forward = -model.cam_mat0[cam_id].reshape(3, 3)[:, 2]
    azimuth = math.degrees(math.atan2(forward[1], forward[0]))
    elevation = math.degrees(math.asin(float(np.clip(forward[2], -1.0, 1.0))))
    if points is None:
        pos = model.cam_pos0[cam_id]
        distance = max(float(np.dot(np.asarray(Camera(None).lookat) - pos, forward)), 0.5)
        return azimuth, elevation, distance, pos + distance * forward
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = FIT_MARGIN * math.tan(math.radians(model.vis.global_.fovy) / 2)
    tan_h = tan_v * aspect
    x, y, z = points @ right, points @ up, points @ forward
    # the camera at X right, Y up, Z forward: each point within both pairs of the frustum's faces
    a, b = np.min(z + x / tan_h), np.min(z - x / tan_h)
    c, d = np.min(z + y / tan_v), np.min(z - y / tan_v)
    eye_z = min((a + b) / 2, (c + d) / 2)
    eye = tan_h * (a - b) / 2 * right + tan_v * (c - d) / 2 * up + eye_z * forward
    distance = max(float((z.min() + z.max()) / 2 - eye_z), 0.5)
    return azimuth, elevation, distance, eye + distance * forward


def _check_window() -> None:
    """RenderError unless GLFW opens a (hidden) window on the display: MuJoCo's viewer would wait
    forever for a window it failed to open."""
    import glfw

    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    reporting, glfw.ERROR_REPORTING = glfw.ERROR_REPORTING, "raise"
    try:
        if not glfw.init():
            raise RenderError("GLFW did not start")
        glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
        window = glfw.create_window(64, 64, "kr5sim", None, None)
        glfw.destroy_window(window)
        glfw.default_window_hints()
    except Exception as exc:  # glfw.GLFWError, or a library that does not load
        text = re.sub(r"^\(\d+\) b?(['\"])(.*)\1$", r"\2", " ".join(str(exc).split()))  # GLFWError's
        raise RenderError(
            f"the viewer cannot open a window on the display {display} ({text}): {NO_DISPLAY}"
        ) from None
    finally:
        glfw.ERROR_REPORTING = reporting


if __name__ == "__main__":
    from kr5sim.viz.viewer import child_main as _main  # the package's copy of this module, not __main__'s

    sys.exit(_main(sys.argv[1:]))
