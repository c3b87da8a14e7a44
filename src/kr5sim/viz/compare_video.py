"""One video of several runs of one task: the arms side by side (a pane each, with its own overlay and
label; two or three in a row, four in a 2x2 grid), or two overlaid (the first run's arm opaque, the
second's translucent in one scene, both trails drawn, each run's overlay in its half of the frame).

Runs of different lengths play together on the simulation clock: a run that has ended holds its last
frame. The trail's error scale is one for all the runs (`"auto"`: fitted to the worst of them), so
that the same colour means the same error in every pane.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance
from kr5sim.checks import size as check_size_arg
from kr5sim.errors import InputError
from kr5sim.files import atomic_path, check_output
from kr5sim.sim import SimLog
from kr5sim.viz.frames import FrameRenderer
from kr5sim.viz.overlay import Overlay, fit_scale
from kr5sim.viz.scene import DEFAULT, DEFAULT_FPS, DEFAULT_SIZE, Camera, Scene, check_size
from kr5sim.viz.video import Progress, encode_frames

MAX_VIDEO = (3840, 2160)  # [px] the largest H.264 frame that browsers and players decode (4K UHD)
LAYOUTS = ("side", "overlay")  # the arms side by side (2-4 runs), or overlaid in one scene (2 runs)
"""A comparison video's layouts: side (the arms side by side, 2-4 runs) or overlay (in one scene, 2 runs)."""
Frame = NDArray[np.uint8]


def grid(count: int) -> tuple[int, int]:
    """(rows, columns) of the panes for `count` runs: one row up to three, 2x2 for four."""
    return (2, 2) if count == 4 else (1, count)


def video_size(count: int, layout: str, size: tuple[int, int]) -> tuple[int, int]:
    """The video's (width, height) [px] for `count` runs: `size` is a pane's with `layout` "side".

    Args:
        count: the number of runs
        layout: "side" or "overlay" (`LAYOUTS`)
        size: a pane's (width, height) with "side", the frame's with "overlay" [px]
    """
    if layout != "side":
        return size
    rows, cols = grid(count)
    return size[0] * cols, size[1] * rows


def write_comparison_video(
    logs: Sequence[SimLog], labels: Sequence[str], target: str | Path, layout: str = "side", **options: Any
) -> Path:
    """Render the runs `logs` (named `labels`) into one H.264 MP4 at `target`, atomically (see
    `encode_comparison` for `layout` and the options); returns the path.

    Args:
        logs: the runs
        labels: their names, one per run
        target: the .mp4 file
        layout: "side" (the arms side by side, 2-4 runs) or "overlay" (in one scene, 2 runs)
        **options: `encode_comparison`'s fps, size, camera, error_scale, progress, overlay
    """
    target = check_output(target, ".mp4", "video")
    with atomic_path(target) as tmp:
        encode_comparison(logs, labels, tmp, layout, name=target, **options)
    return target


def encode_comparison(  # noqa: PLR0913  (the video's options, each a documented keyword)
    logs: Sequence[SimLog],
    labels: Sequence[str],
    path: Path,
    layout: str = "side",
    fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: Camera = DEFAULT,
    error_scale: float | str = "auto",
    progress: Progress | None = None,
    name: Path | None = None,
    overlay: bool = True,
) -> None:
    """Render the runs `logs` (named `labels`) into the MP4 file `path` (not atomically); `size` is a
    pane's (width, height) [px] with `layout` "side", the whole frame's with "overlay"; `name` is the
    file messages speak of; `overlay`: each run's text and colour bar on the frames.

    Args:
        logs: the runs
        labels: their names, one per run
        path: the .mp4 file
        layout: "side" or "overlay" (`LAYOUTS`)
        fps: frames per second of simulation time [1/s]
        size: a pane's (width, height) with "side", the frame's with "overlay" [px]
        camera: the camera
        error_scale: the trails' error scale [mm], or "auto" (one for all the runs)
        progress: called with the fraction of frames rendered
        name: the file messages speak of; None: `path`
        overlay: draw each run's overlay
    """
    logs = [instance(log, SimLog, "logs", "from kr5sim.run or kr5sim.compare") for log in logs]
    if not 2 <= len(logs) <= 4 or len(labels) != len(logs):
        raise InputError(
            f"give 2 to 4 runs and a label each, got {len(logs)} runs and {len(labels)} labels", arg="logs"
        )
    if layout not in LAYOUTS:
        raise InputError(f"must be one of {', '.join(LAYOUTS)}, got {layout!r}", arg="layout")
    if layout == "overlay" and len(logs) > 2:
        raise InputError(
            f"overlays two runs (a third translucent arm could not be told apart), got"
            f" {len(logs)}: use side for 3 or 4",
            arg="layout",
        )
    size, camera = check_size_arg(size), instance(camera, Camera, "camera")
    whole = video_size(len(logs), layout, size)
    if whole[0] > MAX_VIDEO[0] or whole[1] > MAX_VIDEO[1]:
        most = "x".join(map(str, MAX_VIDEO))
        raise InputError(
            f"{len(logs)} panes of {size[0]}x{size[1]} make a {whole[0]}x{whole[1]} video, more"
            f" than {most} (what browsers and players decode): give a smaller size",
            arg="size",
        )
    scale = fit_scale(logs, error_scale)
    if layout == "side":
        panes = [
            _pane(log, [label], fps, size, camera, scale, overlay)
            for log, label in zip(logs, labels, strict=True)
        ]
    else:
        marked = [f"{labels[0]} (opaque)", *(f"{label} (translucent)" for label in labels[1:])]
        panes = [_pane(logs[0], marked, fps, size, camera, scale, overlay, ghosts=logs[1:])]
    count = max(len(pane.renderer.scene) for pane in panes)
    try:
        encode_frames(_tiled(panes, count), count, path, fps, whole, progress, name=name or path)
    finally:
        for pane in panes:
            pane.renderer.close()


@dataclass
class _Pane:
    """A renderer and the overlays on its frames, each on its own columns of the frame (`cols`)."""

    renderer: FrameRenderer
    overlays: list[tuple[Overlay, slice]]

    def frame(self, k: int) -> Frame:
        """Frame k (the last, past the end) with its overlays drawn."""
        k = min(k, len(self.renderer.scene) - 1)
        frame = self.renderer.render(k)
        for overlay, cols in self.overlays:
            overlay.apply(frame[:, cols], k)
        return frame


def _pane(
    log: SimLog,
    labels: Sequence[str],
    fps: float,
    size: tuple[int, int],
    camera: Camera,
    scale: float,
    overlay: bool,
    ghosts: Sequence[SimLog] = (),
) -> _Pane:
    """One pane: a run (and its `ghosts`, drawn translucent over it, each with its overlay in its own
    column of the frame)."""
    scene = Scene(log, fps, scale, ghosts=ghosts)
    check_size(scene.model, *size)
    renderer = FrameRenderer(scene, *size, camera)
    edges = np.linspace(0, size[0], len(labels) + 1).round().astype(int)
    steps = [scene.steps, *scene.ghost_steps]
    overlays = [
        (
            Overlay(
                run,
                steps[j],
                int(edges[j + 1] - edges[j]),
                size[1],
                scale,
                labels[j],
                "left" if j == 0 and len(labels) > 1 else "right",
            ),
            slice(edges[j], edges[j + 1]),
        )
        for j, run in enumerate([log, *ghosts] if overlay else [])
    ]
    return _Pane(renderer, overlays)


def _tiled(panes: list[_Pane], count: int) -> Iterator[Frame]:
    """Frame k of every pane (a pane past its end holds its last), with its overlays, tiled."""
    rows, cols = grid(len(panes))
    for k in range(count):
        tiles = [pane.frame(k) for pane in panes]
        if len(tiles) == 1:
            yield tiles[0]
            continue
        blank = np.zeros_like(tiles[0])
        tiles += [blank] * (rows * cols - len(tiles))
        yield np.vstack([np.hstack(tiles[r * cols : (r + 1) * cols]) for r in range(rows)])
