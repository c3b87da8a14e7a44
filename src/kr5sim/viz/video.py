"""Off-screen MP4 videos and PNG stills of a simulated run (frames from `kr5sim.viz.frames`, EGL or OSMesa),
with the time, the errors, the set-up and a colour bar drawn on each frame (`kr5sim.viz.overlay`; on
by default).

Shadows, reflections and multisampling are off and curved shapes have 12 slices: with Mesa's software
renderer (no GPU) that is about 16x faster than the scene's full quality (61 against 3.7 frames/s on
the circle at 640x360). Frames go to ffmpeg (the binary imageio-ffmpeg ships, driven by mediapy's
`VideoWriter`, which reports ffmpeg's exit status) from a writer thread: x264 `veryfast` on one
thread, so it takes little from the renderer, H.264 in yuv420p, into a temporary file renamed into
place at the end.
"""

from __future__ import annotations

import queue
import re
import subprocess
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance
from kr5sim.checks import size as check_size_arg
from kr5sim.errors import RenderError
from kr5sim.files import atomic_path, check_output, naming
from kr5sim.sim import SimLog
from kr5sim.viz import gl as _gl
from kr5sim.viz.frames import FrameRenderer
from kr5sim.viz.overlay import ERR_SCALE_MM, Overlay, check_error_scale, check_label
from kr5sim.viz.scene import (
    DEFAULT,
    DEFAULT_FPS,
    DEFAULT_SIZE,
    Camera,
    Scene,
    camera_id,
    check_fps,
    check_size,
    scene_model,
)

Progress = Callable[[float], None]  # told the fraction done, 0..1
CRF = 15  # x264 constant rate factor (lower is better; 15 is near-transparent for these scenes)


def check_request(
    size: tuple[int, int],
    video: str | Path | None = None,
    still: str | Path | None = None,
    camera: Camera | None = None,
    fps: float = DEFAULT_FPS,
    gl: bool = True,
    error_scale: float | str = ERR_SCALE_MM,
    label: str | None = None,
) -> None:
    """Refuse a bad size, fps, camera, file name, error scale, label or (with `gl`) GL backend before
    anything is simulated.

    Args:
        size: (width, height) [px]
        video: the .mp4 file asked for, or None
        still: the .png file asked for, or None
        camera: the camera, or None
        fps: frames per second of simulation time [1/s]
        gl: check the GL backend too
        error_scale: the trail's error scale [mm], or "auto"
        label: the overlay's first line, or None

    Raises:
        InputError: a bad size, fps, camera, file name, error scale or label.
        RenderError: no usable GL backend (with `gl`).
    """
    check_fps(fps)
    check_error_scale(error_scale)
    check_label(label)
    if video is not None:
        check_output(video, ".mp4", "video")
    if still is not None:
        check_output(still, ".png", "still")
    model = scene_model()
    check_size(model, *size)
    if camera is not None and camera.name is not None:
        camera_id(model, camera.name)
    if gl and _gl.problem:
        raise RenderError(_gl.problem)


def write_video(  # noqa: PLR0913  (the video's options, each a documented keyword)
    log: SimLog,
    target: str | Path,
    fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: Camera = DEFAULT,
    progress: Progress | None = None,
    *,
    error_scale: float | str = ERR_SCALE_MM,
    overlay: bool = True,
    label: str | None = None,
) -> Path:
    """Render the run to an H.264 MP4 at `target`, atomically (checked before it replaces an earlier
    file); returns the path.

    Args:
        log: the run (from `kr5sim.simulate` or `kr5sim.run`).
        target: the .mp4 file.
        fps: frames per second of simulation time [1/s].
        size: (width, height) [px], even.
        camera: the camera.
        progress: called with the fraction of frames rendered.
        error_scale: the error [mm] at which the trail (and the colour bar) turns red, or "auto"
            (fitted to the run: `kr5sim.viz.overlay.auto_error_scale`).
        overlay: draw the time, errors, set-up and colour bar on each frame (`kr5sim.viz.Overlay`).
        label: a first line for the overlay (for comparisons, "A: analytic"), or None.
    """
    instance(log, SimLog, "log", "from kr5sim.simulate or kr5sim.run")
    target = check_output(target, ".mp4", "video")
    size, camera = check_size_arg(size), instance(camera, Camera, "camera")
    check_error_scale(error_scale)
    check_label(label)
    with atomic_path(target) as tmp:
        encode_video(
            log,
            tmp,
            fps,
            size,
            camera,
            progress,
            target,
            error_scale=error_scale,
            overlay=overlay,
            label=label,
        )
    return target


def encode_video(  # noqa: PLR0913  (the video's options, each a documented keyword)
    log: SimLog,
    path: Path,
    fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: Camera = DEFAULT,
    progress: Progress | None = None,
    name: Path | None = None,
    *,
    error_scale: float | str = ERR_SCALE_MM,
    overlay: bool = True,
    label: str | None = None,
) -> None:
    """Render the run into the MP4 file `path` (not atomically: `write_video` is) and read it back:
    RenderError unless it decodes to every frame at `size`. `name` is the file messages speak of;
    `error_scale`, `overlay` and `label` as in `write_video`.

    Args:
        log: the run
        path: the .mp4 file
        fps: frames per second of simulation time [1/s]
        size: (width, height) [px], even
        camera: the camera
        progress: called with the fraction of frames rendered
        name: the file messages speak of; None: `path`
        error_scale: the trail's error scale [mm], or "auto"
        overlay: draw the overlay on each frame
        label: the overlay's first line, or None
    """
    scene = Scene(log, fps, error_scale)
    text = Overlay.for_scene(scene, *size, check_label(label)) if overlay else None
    renderer = FrameRenderer(scene, *size, camera)
    try:
        frames = renderer.frames()
        if text is not None:
            frames = (text.apply(frame, k) for k, frame in enumerate(frames))
        encode_frames(frames, len(scene), path, fps, size, progress, name)
    finally:
        renderer.close()


def encode_frames(
    frames: Iterable[NDArray[np.uint8]],
    count: int,
    path: Path,
    fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    progress: Progress | None = None,
    name: Path | None = None,
) -> None:
    """Encode `count` frames ((height, width, 3) uint8, `size` = (width, height)) into the MP4 file
    `path` at `fps` (not atomically) and read it back: RenderError unless it has them all. `name` is
    the file messages speak of."""
    import imageio_ffmpeg
    import mediapy

    name = name or path
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    writer = mediapy.VideoWriter(
        path,
        (size[1], size[0]),
        codec="h264",
        fps=fps,
        crf=CRF,
        encoded_format="yuv420p",
        ffmpeg_args=["-preset", "veryfast", "-threads", "1"],
    )
    _encode_in_background(writer, iter(frames), count, progress, name)
    check_video(path, name, count, size)


def check_video(path: Path, target: Path, frames: int, size: tuple[int, int]) -> None:
    """Read the encoded file back before it replaces `target`: RenderError unless ffmpeg reads it
    through (demuxed, not decoded: 20 ms rather than 0.2 s for the paper's circle) and finds `frames`
    frames of `size` (width, height) in its video stream."""
    import imageio_ffmpeg

    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path)]
    command += ["-map", "0:v:0", "-c", "copy", "-f", "null", "-"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, errors="replace", check=False)
    except OSError as exc:
        raise RenderError(f"cannot run ffmpeg to read {target} back ({exc}); {target} is unchanged") from None
    text = done.stderr
    counts = re.findall(r"frame=\s*(\d+)", text)
    shape = re.search(r"Video: .*?, (\d+)x(\d+)", text)
    if done.returncode or not counts or not shape:
        first = (text.strip().splitlines() or [f"ffmpeg exited with {done.returncode}"])[-1]
        raise RenderError(
            f"the video encoded for {target} does not read back ({first}); {target} is unchanged"
        )
    count, found = int(counts[-1]), (int(shape[1]), int(shape[2]))
    if count != frames or found != tuple(size):
        raise RenderError(
            f"the video encoded for {target} has {count} frames of {found}, not {frames} of {size};"
            f" {target} is unchanged"
        )


def _encode_in_background(
    writer: Any, frames: Iterator[NDArray[np.uint8]], count: int, progress: Progress | None, target: Path
) -> None:
    """Feed frames to the video writer from a thread, so encoding runs beside rendering."""
    pending: queue.Queue[NDArray[np.uint8] | None] = queue.Queue(maxsize=16)
    failure: list[BaseException] = []

    def encode() -> None:
        done = False  # the end marker has been taken
        try:
            with writer:  # starts ffmpeg; on leaving, waits for it and raises on a non-zero exit
                while (frame := pending.get()) is not None:
                    writer.add_image(frame)
                done = True
        except BaseException as exc:  # reported on the main thread
            failure.append(exc)
            while not done:  # drain up to the end marker so the renderer never blocks
                done = pending.get() is None

    thread = threading.Thread(target=encode, name="kr5sim-encoder", daemon=True)
    thread.start()
    try:
        for k, frame in enumerate(frames):
            if failure:
                break
            pending.put(frame)
            if progress:
                progress((k + 1) / count)
    finally:
        pending.put(None)
        thread.join()
    if failure:
        text = str(failure[0]).replace(f"Error writing '{writer.path}':", "").strip()
        detail = (text.splitlines() or ["ffmpeg stopped with an error (a full disk?)"])[-1].strip()
        raise RenderError(f"encoding {target} failed: {detail}; {target} is unchanged")


def write_still(
    log: SimLog,
    target: str | Path,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: Camera = DEFAULT,
    fps: float = DEFAULT_FPS,
    *,
    error_scale: float | str = ERR_SCALE_MM,
    overlay: bool = True,
    label: str | None = None,
) -> Path:
    """One PNG frame at the last logged step (the whole trail drawn), atomically; returns the path.
    `error_scale`, `overlay` and `label` as in `write_video`.

    Args:
        log: the run (from `kr5sim.simulate` or `kr5sim.run`)
        target: the .png file
        size: (width, height) [px], even
        camera: the camera
        fps: frames per second the trail is cut into [1/s]
        error_scale: the trail's error scale [mm], or "auto"
        overlay: draw the overlay on the frame
        label: the overlay's first line, or None
    """
    import imageio.v3 as iio

    instance(log, SimLog, "log", "from kr5sim.simulate or kr5sim.run")
    target = check_output(target, ".png", "still")
    size, camera = check_size_arg(size), instance(camera, Camera, "camera")
    scene = Scene(log, fps, error_scale, to_end=True)
    text = Overlay.for_scene(scene, *size, check_label(label)) if overlay else None
    renderer = FrameRenderer(scene, *size, camera)
    try:
        frame = renderer.render(len(scene) - 1)
    finally:
        renderer.close()
    if text is not None:
        text.apply(frame, len(scene) - 1)
    with atomic_path(target) as tmp, naming(target):
        iio.imwrite(tmp, frame, extension=".png")
    return target
