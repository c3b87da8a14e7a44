"""Videos and stills: frame count and size, content (not blank, moving, the trail where the path is),
both off-screen backends, and clear errors that leave no file behind."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import imageio
import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from kr5sim import SimLog, run
from kr5sim.viz import video
from kr5sim.viz.scene import Scene


@pytest.fixture(scope="module")
def short_run() -> SimLog:
    """The paper's line at 1 m/s with 4 m/s^2 ramps: about 1.3 s simulated."""
    return run("line", speed=1.0, accel=4.0, rate=50, settle=0.1)


def decode(path: Path) -> list[np.ndarray]:
    with imageio.get_reader(path, format="ffmpeg") as reader:  # its len() is inf: iterate
        return [frame for frame in reader]


def test_video_has_one_frame_per_1_over_fps_at_the_requested_size(tmp_path: Path, short_run: SimLog) -> None:
    """The MP4 decodes to duration x fps frames (+-1) of the requested size; frames are not blank and
    change while the arm moves; nothing but the MP4 is left in the folder."""
    target = video.write_video(short_run, tmp_path / "run.mp4", fps=20, size=(320, 180))
    frames = decode(target)
    duration = short_run.t[-1]
    assert abs(len(frames) - duration * 20) <= 1
    assert all(f.shape == (180, 320, 3) for f in frames)
    assert all(f.std() > 10 for f in frames)  # not blank
    moving = [k for k in range(1, len(frames)) if (k / 20) < short_run.summary["path_duration_s"]]
    diffs = [np.abs(frames[k].astype(int) - frames[k - 1].astype(int)).mean() for k in moving]
    assert min(diffs) > 0.05
    assert [p.name for p in tmp_path.iterdir()] == ["run.mp4"]


def project(model: mujoco.MjModel, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (n, 2) of world points [m] in the `overview` camera (pinhole, MuJoCo's fovy)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = model.camera("overview").id
    pos, rot = data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3)
    local = (points - pos) @ rot  # camera frame: x right, y up, looking along -z
    focal = (height / 2) / np.tan(np.radians(model.cam_fovy[cam]) / 2)
    u = width / 2 + focal * local[:, 0] / -local[:, 2]
    v = height / 2 - focal * local[:, 1] / -local[:, 2]
    return np.stack([u, v], axis=1)


def test_trail_is_drawn_where_the_end_effector_went(tmp_path: Path, short_run: SimLog) -> None:
    """In the last frame, trail-green pixels lie near the camera projection of the logged ee positions."""
    width, height = 640, 360
    # without the overlay: its colour bar is green too
    still = iio.imread(
        video.write_still(short_run, tmp_path / "end.png", size=(width, height), overlay=False)
    )
    r, g, b = (still[..., i].astype(int) for i in range(3))
    green = (g > r + 60) & (g > b + 60)
    assert green.sum() > 50
    scene = Scene(short_run)
    pixels = project(scene.model, short_run.ee_pos[:: max(1, len(short_run) // 60)], width, height)
    near = 0
    for u, v in pixels:
        ys, xs = slice(max(int(v) - 4, 0), int(v) + 5), slice(max(int(u) - 4, 0), int(u) + 5)
        near += bool(green[ys, xs].any())
    assert near >= 0.6 * len(pixels)  # some of the trail hides behind the arm
    # and the green is the trail's: with the trail hidden it is gone
    far = ~np.zeros_like(green)
    for u, v in pixels:
        far[max(int(v) - 12, 0) : int(v) + 13, max(int(u) - 12, 0) : int(u) + 13] = False
    assert green[far].sum() < 0.05 * green.sum()


BACKENDS = [
    pytest.param("egl", marks=pytest.mark.skipif(not ctypes.util.find_library("EGL"), reason="no libEGL")),
    pytest.param(
        "osmesa",
        marks=pytest.mark.skipif(
            not ctypes.util.find_library("OSMesa") and not os.environ.get("CI"),
            reason="libosmesa6 is not installed (.ci/run installs it)",
        ),
    ),
]


def kr5sim_cli(
    args: list[str], gl: str | None, cwd: Path, report_backend: bool = False, **extra_env: str
) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(extra_env)
    if gl is not None:
        env["MUJOCO_GL"] = gl
    code = "import sys; from kr5sim.app.cli import main; code = main(sys.argv[1:]); "
    if report_backend:  # which GL context class mujoco's Renderer used
        code += "import mujoco; print('backend', mujoco.GLContext.__module__.split('.')[-1]); "
    code += "sys.exit(code)"
    return subprocess.run(
        [sys.executable, "-c", code, *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("gl", BACKENDS)
def test_both_backends_render(tmp_path: Path, gl: str) -> None:
    """`kr5sim run --still` works with MUJOCO_GL=egl and with MUJOCO_GL=osmesa, each in its own process,
    and that backend is the one mujoco used."""
    args = ["run", "--speed", "1", "--accel", "4", "--settle", "0", "--still", "s.png", "--size", "160x90"]
    done = kr5sim_cli(args, gl, tmp_path, report_backend=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == f"backend {gl}"
    image = iio.imread(tmp_path / "s.png")
    assert image.shape == (90, 160, 3) and image.std() > 10


@pytest.mark.parametrize(
    ("args", "gl", "message"),
    [
        (["--video", "v.mp4"], "bogus", "MUJOCO_GL='bogus' is not an OpenGL backend"),
        (["--video", "v.mp4", "--size", "321x180"], None, "width and height must be even"),
        (
            ["--video", "v.mp4", "--size", "4000x2000"],
            None,
            "exceeds the scene's off-screen buffer 1920x1080",
        ),
        (["--video", "v.avi"], None, "must end in .mp4"),
        (["--video", "v.mp4", "--camera", "nowhere"], None, "no camera named 'nowhere'"),
        (["--still", "s.png", "--size", "big"], None, "give WIDTHxHEIGHT"),
    ],
)
def test_bad_render_requests_fail_clearly_and_write_nothing(
    tmp_path: Path, args: list[str], gl: str | None, message: str
) -> None:
    """Exit code 2, one line naming the problem, and no file (not even a partial one)."""
    done = kr5sim_cli(["run", "--speed", "1", "--accel", "4", *args], gl, tmp_path)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_a_failing_encoder_leaves_no_file(tmp_path: Path) -> None:
    """ffmpeg failing (here: /bin/false instead of it) exits 2 with one line and leaves no file."""
    done = kr5sim_cli(
        ["run", "--speed", "1", "--accel", "4", "--video", "v.mp4", "--size", "160x90"],
        None,
        tmp_path,
        IMAGEIO_FFMPEG_EXE="/bin/false",
    )
    assert done.returncode == 2 and "kr5sim run: error:" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_frames_show_the_path_the_growing_trail_and_a_moving_target(short_run: SimLog) -> None:
    """The blue path is drawn before it is traced and stays visible once traced (the trail, narrower,
    shows in its dashes' gaps), the trail grows frame by frame, and the white target crosshair moves
    with the desired pose."""
    scene = Scene(short_run, fps=10)
    renderer = video.FrameRenderer(scene, 640, 360)
    try:
        first, middle, last = (renderer.render(k).astype(int) for k in (0, len(scene) // 2, len(scene) - 1))
    finally:
        renderer.close()

    def count(img: np.ndarray, colour: str) -> int:
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        mask = {
            "green": (g > r + 60) & (g > b + 60),
            "blue": (b > r + 90) & (b > g + 30) & (b > 150),
            "white": (r > 200) & (g > 200) & (b > 200),
        }[colour]
        return int(mask.sum())

    assert count(first, "green") < count(middle, "green") < count(last, "green")
    assert count(first, "blue") > 20 and count(last, "blue") > 0.8 * count(first, "blue")
    white = [np.argwhere((img > 200).all(axis=-1)).mean(axis=0) for img in (first, last)]
    assert count(first, "white") > 20 and count(last, "white") > 20
    assert np.linalg.norm(white[0] - white[1]) > 20  # pixels: the target moved along the line
