"""`kr5sim view` for real: the viewer's window on an X server (Xvfb) shows the arm where its joint
angles put it, and a run's desired path and trail; without a display, or with one that cannot be
opened, the command says so in one line and exits 2. The playback clock's keys are tested on their own.
"""

from __future__ import annotations

import argparse
import functools
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from kr5sim.app.cli.view import add_view, cmd_view
from kr5sim.errors import InputError, RenderError
from kr5sim.viz.viewer import BACKSPACE, LEFT, RIGHT, SPACE, Player, view

XVFB = shutil.which("Xvfb")
WAIT_S = 90.0  # [s] at most, for Xvfb to start and for the window to show what is looked for (a
# deadline, not a speed: software GL on a loaded 2-core machine can take tens of seconds)
# `kr5sim view ARGS` through the real entry point (signals, errors), registered if it is not yet
CHILD = """
import sys
from kr5sim.app.cli import main, parser, commands
from kr5sim.app.cli.view import add_view, cmd_view
build = parser.build_parser
def with_view():
    built = build()
    sub = next(a for a in built._actions if a.dest == "command")
    if "view" not in sub.choices:
        add_view(sub.add_parser("view"))
    return built
parser.build_parser = with_view
commands.COMMANDS.setdefault("view", cmd_view)
sys.exit(main(sys.argv[1:]))
"""


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_view(parser.add_subparsers(dest="command").add_parser("view"))
    return parser.parse_args(["view", *argv])


def test_player_keys() -> None:
    """Space pauses, Right and Left step one frame only when paused, Backspace restarts; the end holds
    the last frame, or wraps with loop."""
    player = Player(count=10, fps=10.0, playback=2.0, loop=False)
    assert player.advance(0.2) == 4  # 0.4 s of simulation at 2x
    player.press(RIGHT)  # not paused: no step
    assert player.advance(0.0) == 4
    player.press(SPACE)
    assert player.advance(5.0) == 4  # paused: time stands
    player.press(RIGHT)
    player.press(RIGHT)
    player.press(LEFT)
    assert player.advance(0.0) == 5
    player.press(SPACE)
    assert player.advance(10.0) == 9  # held at the last frame
    player.press(BACKSPACE)
    assert player.advance(0.0) == 0
    looping = Player(count=10, fps=10.0, playback=1.0, loop=True)
    assert looping.advance(1.25) == 2  # 1.25 s into a 1 s loop


def test_view_refuses_bad_input() -> None:
    with pytest.raises(InputError, match="six finite joint angles"):
        view(q=[0.0, 1.0])
    with pytest.raises(InputError, match="playback"):
        view(q=np.zeros(6), playback=0.0)
    with pytest.raises(InputError, match="exit_after"):
        view(q=np.zeros(6), exit_after=-1.0)


def test_no_display_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from kr5sim.app.cli import _run
    from kr5sim.app.cli.commands import COMMANDS

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setitem(COMMANDS, "view", cmd_view)
    with pytest.raises(RenderError, match="needs a display"):
        view(q=np.zeros(6))
    assert _run(_parse(["--q", "0", "0", "0", "0", "0", "0"])) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("kr5sim view: error: the viewer needs a display (DISPLAY is not set)")
    assert "kr5sim run --video" in lines[0] and "xvfb-run" in lines[0]


def test_display_that_cannot_be_opened_is_one_line_and_exit_2(tmp_path: Path) -> None:
    """DISPLAY names no X server: the viewer's process says GLFW's reason, in one line."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY")
    }
    env["DISPLAY"] = ":32767"  # no server listens there
    done = subprocess.run(
        [sys.executable, "-c", CHILD, "view", "--q", *"0 0 0 0 0 0".split()],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, lines
    assert "cannot open a window on the display :32767" in lines[0] and "kr5sim run --video" in lines[0]


@pytest.fixture(scope="module")
def display() -> Iterator[str]:
    """A fresh Xvfb server, 1280x800, on a display number it picks itself (-displayfd); stopped at
    the end of the module."""
    if XVFB is None:
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb): the viewer needs an X server")
    read, write = os.pipe()
    server = subprocess.Popen(
        [XVFB, "-displayfd", str(write), "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
        pass_fds=(write,),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    try:
        number = b""
        deadline = time.monotonic() + WAIT_S
        while not number.endswith(b"\n") and time.monotonic() < deadline and server.poll() is None:
            if select.select([read], [], [], 0.2)[0]:
                number += os.read(read, 16) or b"\n"
        if not number.strip().isdigit():
            pytest.fail(f"Xvfb did not start (exit code {server.poll()})")
        yield f":{int(number)}"
    finally:
        os.close(read)
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


def _children(pid: int) -> list[int]:
    """The processes whose parent is `pid` (Linux's /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _masks(shot: np.ndarray) -> dict[str, np.ndarray]:
    """Pixels of the arm's KUKA orange, the desired path's blue and the trail's green (lit or shaded)."""
    r, g, b = (shot[..., i].astype(np.int_) for i in range(3))
    return {
        "orange": (r > 140) & (g > 0.25 * r) & (g < 0.65 * r) & (b < 0.25 * r),
        "blue": (b > 190) & (r < 90) & (g < 0.75 * b),
        "green": (g > 150) & (r < 0.5 * g) & (b < 0.5 * g),
    }


def _watch(display: str, argv: list[str], glfw: bool, ready: Callable[[np.ndarray], bool]) -> np.ndarray:
    """Start `kr5sim view ARGV` on `display`, grab the window (the screen's drawn part: no window
    manager puts it elsewhere than the top left) until `ready(window)`, stop the viewer (SIGTERM, as
    a user's Ctrl-C) and return that window's pixels. `glfw`: start it with MUJOCO_GL=glfw (else it
    chooses EGL and replays in a GLFW child process)."""
    from PIL import ImageGrab

    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY")
    }
    env["DISPLAY"] = display
    if glfw:
        env["MUJOCO_GL"] = "glfw"
    viewer = subprocess.Popen(
        [sys.executable, "-c", CHILD, "view", *argv, "--exit-after", "240"],
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    family = [viewer.pid]
    try:
        deadline = time.monotonic() + WAIT_S
        while True:
            family = [viewer.pid, *_children(viewer.pid)]
            window = _window(np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB")))
            if window.size and ready(window):
                break
            if viewer.poll() is not None or time.monotonic() > deadline:
                found = {name: int(m.sum()) for name, m in _masks(window).items()}
                said = viewer.communicate(timeout=30)[1] if viewer.poll() is not None else "(still running)"
                pytest.fail(
                    f"the window never showed what was expected (found {found}; exit {viewer.poll()}):"
                    f" {said.strip()[-500:]}"
                )
            time.sleep(0.3)
        viewer.send_signal(signal.SIGTERM)
        _, err = viewer.communicate(timeout=30)
        assert viewer.returncode == 130, err
        assert err.strip().splitlines()[-1] == "kr5sim view: interrupted"
    finally:
        if viewer.poll() is None:
            viewer.kill()
            viewer.wait()
    for pid in family[1:]:  # the GLFW process of the replay ended with it
        assert not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text().split()[2]
    return window


def _window(shot: np.ndarray) -> np.ndarray:
    """The drawn part of the screen (the rest is Xvfb's black): the viewer's window."""
    rows, cols = np.nonzero(shot.any(axis=-1))
    return shot[: rows.max() + 1, : cols.max() + 1] if rows.size else shot[:0, :0]


@functools.lru_cache(maxsize=8)
def _reference(q_deg: tuple[float, ...], height: int, width: int) -> np.ndarray:
    """The arm's orange as MuJoCo draws it off screen at q [deg] from the viewer's starting camera (the
    default camera's direction, framing the arm in a window of this shape)."""
    import mujoco

    from kr5sim.viz import DEFAULT_CAMERA, Camera
    from kr5sim.viz import viewer as _viewer

    start = Camera(DEFAULT_CAMERA)
    model, data, count, show = _viewer._content(
        _viewer._request(None, np.radians(q_deg), 1.0, False, None, start)
    )
    points = _viewer.framing(model, data, count, show)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.azimuth, camera.elevation, camera.distance, camera.lookat[:] = _viewer._view_point(
        model, start, points, width / height
    )
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera)
        return _masks(renderer.render())["orange"]


def _overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two masks."""
    return float((a & b).sum() / max((a | b).sum(), 1))


@pytest.mark.slow
def test_window_shows_the_arm_where_its_joints_put_it(display: str) -> None:
    """The arm turned by A1 one way, then the other: each time the window's orange (the arm) is where
    MuJoCo draws it off screen from the same camera (a black window, one without the arm or with
    another camera fails), the two pictures different (the start camera frames each pose, so the arm
    stays in the middle: its two masks barely overlap), and no trail is drawn for a pose."""
    shots = []
    for theta1 in (60.0, -60.0):
        q = [theta1, -20.0, 10.0, 0.0, 30.0, 0.0]

        def ready(window: np.ndarray, q: list[float] = q) -> bool:
            orange = _masks(window)["orange"]
            return orange.sum() > 3000 and _overlap(orange, _reference(tuple(q), *orange.shape)) > 0.8

        window = _watch(display, ["--q", *(f"{v:g}" for v in q)], glfw=True, ready=ready)
        masks = _masks(window)
        assert masks["green"].sum() < 100  # at most the end-effector's site: no trail
        shots.append(masks["orange"])
    assert _overlap(shots[0], shots[1]) < 0.3  # two poses, two pictures (the camera frames each arm)


@pytest.mark.slow
def test_window_plays_a_run_with_its_path_and_trail(display: str) -> None:
    """`kr5sim view --path circle` from a process that chose EGL: replayed with GLFW, the window shows
    the arm, the desired circle in blue where the trail (green, drawn over the path) has not yet
    reached, and the trail where it has: looped at half speed, both show for 40 % of each 16.6 s."""

    def ready(window: np.ndarray) -> bool:
        masks = _masks(window)
        return bool(masks["orange"].sum() > 3000 and masks["blue"].sum() > 100 and masks["green"].sum() > 100)

    _watch(display, ["--path", "circle", "--playback", "0.5", "--loop"], glfw=False, ready=ready)


@pytest.mark.slow
def test_a_killed_viewer_leaves_no_window(display: str) -> None:
    """`kr5sim view` from a process that chose EGL replays in a GLFW child; killed with SIGKILL (no
    clean-up of its own), its child ends too and the window goes (the screen is Xvfb's black again)."""
    from PIL import ImageGrab

    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY")
    }
    env["DISPLAY"] = display
    viewer = subprocess.Popen(
        [sys.executable, "-c", CHILD, "view", "--q", *"0 0 0 0 0 0".split(), "--exit-after", "240"],
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    children: list[int] = []
    try:
        deadline = time.monotonic() + WAIT_S
        while True:
            children = _children(viewer.pid)
            window = _window(np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB")))
            if children and window.size and _masks(window)["orange"].sum() > 3000:
                break
            if viewer.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"the viewer never showed the arm (exit {viewer.poll()})")
            time.sleep(0.3)
        viewer.kill()
        viewer.wait(timeout=30)
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            running = [pid for pid in children if _running(pid)]
            shot = np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB"))
            if not running and not shot.any():
                break
            time.sleep(0.3)
        assert not running, f"the GLFW process {running} outlived its parent"
        assert not shot.any(), "the window stayed on the screen"
    finally:
        if viewer.poll() is None:
            viewer.kill()
            viewer.wait()
        for pid in children:
            if _running(pid):
                os.kill(pid, signal.SIGKILL)


def _running(pid: int) -> bool:
    """Whether process `pid` runs (a zombie, ended but not reaped, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
