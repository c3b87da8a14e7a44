"""Benchmark the on-frame overlay: the same video with it (the default) and without it.

Run:  .venv/bin/python benchmarks/bench_overlay.py [--size 640x360] [--fps 30] [--repeat 5] [--path circle]
      [--smoke]
(--smoke: --size 160x90 --fps 5 --repeat 1 --path line)

Both are `video.write_video` on the same run (the paper's circle or line, `kr5sim run` defaults) at the
same size, camera and fps, in the same process, alternately (with, without, without, with, ...) so that both
see the same machine; the first video of each is a warm-up (the GL context, matplotlib's fonts) and
not counted. The whole pipeline each time: the render scene and the overlay built, frames drawn, H.264
encoding fed from a writer thread, the file read back, atomic file. Prints the median frames/s of
both, their ratio (target >= 0.9: the overlay costs at most 10 %), the same ratio by this process's
CPU time per frame (rendering, the overlay, feeding ffmpeg: steadier than wall time when other work
shares the cores), the overlay's own time per frame (`Overlay.apply`) and to build it, and the ratio
those predict (the frame time without it against that plus the overlay's work a frame: the steadiest
on a busy machine). MUJOCO_GL picks the backend (unset: egl, else osmesa, as kr5sim chooses).
"""

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import _common
import numpy as np

from kr5sim import run
from kr5sim.viz import Overlay, video
from kr5sim.viz.scene import Scene, parse_size


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--path", default="circle", choices=("line", "circle"))
    args = _common.parse(parser, size="160x90", fps=5.0, repeat=1, path="line")
    _common.require_rendering()
    size = parse_size(args.size)
    log = run(args.path)
    frames = len(Scene(log, args.fps))
    rates, cpu = {True: [], False: []}, {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeat + 1):
            for overlay in (True, False) if repeat % 2 else (False, True):  # either order as often
                tic, cpu_tic = time.perf_counter(), time.process_time()
                video.write_video(log, Path(tmp) / "v.mp4", args.fps, size, overlay=overlay)
                if repeat:  # the first of each warms up
                    rates[overlay].append(frames / (time.perf_counter() - tic))
                    cpu[overlay].append((time.process_time() - cpu_tic) / frames)
    with_fps, without_fps = (statistics.median(rates[o]) for o in (True, False))
    runs = {o: " ".join(f"{r:.1f}" for r in rates[o]) for o in (True, False)}
    print(f"each repeat [frames/s]: with {runs[True]} | without {runs[False]}")
    build, apply = overlay_times(log, args.fps, size)
    gl = os.environ.get("MUJOCO_GL")
    print(f"MUJOCO_GL={gl}, {args.path}, {size[0]}x{size[1]}, {frames} frames, median of {args.repeat}")
    print(f"write_video without the overlay: {without_fps:6.1f} frames/s")
    print(f"write_video with the overlay:    {with_fps:6.1f} frames/s")
    print(f"Overlay.apply: {apply * 1e3:.3f} ms a frame; building the overlay: {build * 1e3:.1f} ms")
    with_cpu, without_cpu = (statistics.median(cpu[o]) * 1e3 for o in (True, False))
    print(f"this process's CPU a frame (not ffmpeg's): {with_cpu:.2f} ms with, {without_cpu:.2f} without")
    ratio = with_fps / without_fps
    print(f"with / without = {ratio:.3f} (of the medians)")
    # each repeat's two videos ran back to back: their ratio sees the same machine, whatever it does
    paired = statistics.median(w / wo for w, wo in zip(rates[True], rates[False], strict=True))
    print(
        f"with / without, median of the repeats' pairs = {paired:.3f}"
        f" (target >= 0.9: {'met' if paired >= 0.9 else 'MISSED'})"
    )
    print(f"by CPU, without / with = {without_cpu / with_cpu:.3f}")
    added = apply + build / frames  # the overlay's own work a frame, on the rendering thread
    predicted = 1 / without_fps / (1 / without_fps + added)
    print(f"predicted by the overlay's own cost: {predicted:.3f} (the steadiest on a busy machine)")


def overlay_times(log, fps, size):
    """Seconds to build the overlay of the run's scene, and per frame to apply it (median of 5 passes)."""
    scene = Scene(log, fps)
    tic = time.perf_counter()
    overlay = Overlay.for_scene(scene, *size, label="A: analytic")
    build = time.perf_counter() - tic
    frame = np.full((size[1], size[0], 3), 90, dtype=np.uint8)
    passes = []
    for _ in range(5):
        tic = time.perf_counter()
        for k in range(len(scene)):
            overlay.apply(frame, k)
        passes.append((time.perf_counter() - tic) / len(scene))
    return build, statistics.median(passes)


if __name__ == "__main__":
    main()
