"""The video pipeline's speed-ups change no output: frames drawn as a static background plus the moving
part on a shared GL context equal MuJoCo's Renderer drawing the whole scene on a fresh context, video
files do not depend on what the process rendered before, and the paper's render workers end quietly."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest

from kr5sim import SimLog, run
from kr5sim.app import report
from kr5sim.app.cli import main
from kr5sim.viz import video
from kr5sim.viz.frames import FrameRenderer
from kr5sim.viz.scene import STATIC_GROUP, Camera, Scene

SIZE = (320, 180)
FREE = Camera(None, -120.0, -25.0, 2.5, (0.6, 0.0, 0.8))


@pytest.fixture(scope="module")
def runs() -> list[SimLog]:
    """A fast line and a fast circle (about 1.3 s and 2.6 s simulated)."""
    return [
        run("line", speed=1.0, accel=4.0, rate=50, settle=0.1),
        run("circle", speed=1.0, accel=4.0, rate=50, settle=0.1),
    ]


def _fresh_frames(scene: Scene, camera: Camera) -> list[np.ndarray]:
    """Every frame drawn whole by MuJoCo's own Renderer on its own new GL context."""
    renderer = mujoco.Renderer(scene.model, SIZE[1], SIZE[0], max_geom=scene.model.ngeom + 500)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    option = mujoco.MjvOption()
    option.geomgroup[STATIC_GROUP] = 1
    if camera.name is not None:
        cam: int | mujoco.MjvCamera = scene.model.camera(camera.name).id
    else:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.azimuth, cam.elevation, cam.distance = camera.azimuth, camera.elevation, camera.distance
        cam.lookat[:] = camera.lookat
    frames = []
    try:
        for k in range(len(scene)):
            scene.set_frame(k)
            renderer.update_scene(scene.data, camera=cam, scene_option=option)
            frames.append(renderer.render())
    finally:
        renderer.close()
    return frames


@pytest.mark.parametrize("camera", [Camera(), FREE], ids=["overview", "free"])
@pytest.mark.slow
def test_layered_frames_on_a_shared_context_equal_whole_frames_on_fresh_ones(
    runs: list[SimLog], camera: Camera
) -> None:
    """Two videos' frames, one renderer after the other in this process (one GL context, the
    background drawn once each), are the frames MuJoCo's Renderer draws whole on a new context."""
    for log in runs:
        scene = Scene(log, fps=15)
        renderer = FrameRenderer(scene, *SIZE, camera)
        try:
            ours = list(renderer.frames())
            assert renderer.layered and renderer.background is not None
        finally:
            renderer.close()
        theirs = _fresh_frames(scene, camera)
        assert len(ours) == len(theirs) == len(scene)
        assert all(np.array_equal(a, b) for a, b in zip(ours, theirs, strict=True))


def test_a_translucent_geom_makes_every_frame_drawn_whole(runs: list[SimLog]) -> None:
    """A geom with alpha between 0 and 1 cannot be drawn once under the moving part: no layers."""
    scene = Scene(runs[0], fps=15)
    scene.model.geom_rgba[scene.static_ids[-1], 3] = 0.5
    renderer = FrameRenderer(scene, *SIZE)
    try:
        renderer.render(0)
        renderer.render(1)
        assert not renderer.layered and renderer.background is None
    finally:
        renderer.close()


@pytest.mark.slow
def test_a_video_is_the_same_file_after_other_videos_in_the_process(
    tmp_path: Path, runs: list[SimLog]
) -> None:
    """The second of two videos made in this process equals the same video made by a new process."""
    video.write_video(runs[0], tmp_path / "first.mp4", fps=15, size=SIZE)
    second = video.write_video(runs[1], tmp_path / "second.mp4", fps=15, size=SIZE)
    code = """
        import sys
        from kr5sim import run
        from kr5sim.viz import video
        log = run("circle", speed=1.0, accel=4.0, rate=50, settle=0.1)
        video.write_video(log, sys.argv[1], fps=15, size=(320, 180))
    """
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), str(tmp_path / "alone.mp4")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert second.read_bytes() == (tmp_path / "alone.mp4").read_bytes()


FAKE_RENDER = """
    import sys
    from pathlib import Path
    from kr5sim.app import paper
    from kr5sim.app.cli import main

    def fake(job):
        name, planner, path, file, plot = job
        Path(path).write_bytes(b"a video")
        Path(plot).write_bytes(b"a plot")
        return f"{name}_{planner}", {"file": file, "pos_err_max_mm": 0.1, "pos_err_rms_mm": 0.05}

    paper._render_one = fake  # forked workers find it; the pool, its workers and the CLI are real
    for out in ("a", "b"):
        code = main(["paper", "--out", out, "--repeats", "1"])
        assert code == 0, code
"""


@pytest.mark.slow
def test_the_paper_command_ends_its_render_workers_quietly(tmp_path: Path) -> None:
    """`kr5sim paper` (twice, in one process, with the CLI's signal handlers installed as `main`
    does) prints no traceback from its pool workers: they end on their own, not by the CLI's SIGTERM
    handler, which raised KeyboardInterrupt in them."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(FAKE_RENDER)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr, done.stderr
    assert (tmp_path / "b" / "circle_jacobian.mp4").read_bytes() == b"a video"


def test_paper_jobs_sets_the_render_processes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`kr5sim paper --jobs N` renders in N processes (the default: one per core)."""
    seen: list[int | None] = []

    def fake(paths, progress=None, workers=None, meanwhile=None, plots=()):  # type: ignore[no-untyped-def]
        seen.append(workers)
        if meanwhile:
            meanwhile()
        for p in (*paths, *plots):
            Path(p).write_bytes(b"a video or a plot")
        return {}

    monkeypatch.setattr(report, "render_videos", fake)
    for extra in (["--jobs", "1"], []):
        assert main(["paper", "--out", str(tmp_path / "out"), "--repeats", "1", *extra]) == 0
    assert seen == [1, None]
    assert main(["paper", "--out", str(tmp_path / "out"), "--jobs", "0"]) == 2
