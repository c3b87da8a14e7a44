"""Benchmark the video pipeline against a bare update_scene + render loop at the same size.

Run:  .venv/bin/python benchmarks/bench_render.py [--size 640x360] [--fps 30]

Both render the same render scene (the paper's circle or line, its trail and target, `kr5sim run`
defaults) with the same camera, in the same process: the bare loop calls update_scene + render as
many times as the run has frames, on one mid-run state (half the trail drawn), and keeps nothing;
the pipeline is `video.write_video` (frames placed at k / fps, H.264 encoding by ffmpeg fed from a
writer thread, atomic file). Prints frames/s of both and their ratio (target >= 0.85). MUJOCO_GL
picks the backend (egl by default).
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

from kr5sim import run
from kr5sim.viz import video
from kr5sim.viz.scene import Scene, parse_size


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--path", default="circle", choices=("line", "circle"))
    args = parser.parse_args()
    size = parse_size(args.size)
    log = run(args.path)
    scene = Scene(log, args.fps)
    frames = len(scene)
    bare_fps, pipe_fps = [], []
    for _ in range(args.repeat):
        renderer = video.FrameRenderer(scene, *size)
        renderer.render(0)  # warm up the context
        scene.set_frame(frames // 2)  # a mid-run state, half the trail drawn
        tic = time.perf_counter()
        for _ in range(frames):
            renderer.renderer.update_scene(scene.data, camera=renderer.camera)
            renderer.renderer.render()
        bare_fps.append(frames / (time.perf_counter() - tic))
        renderer.close()
        with tempfile.TemporaryDirectory() as tmp:
            tic = time.perf_counter()
            video.write_video(log, Path(tmp) / "line.mp4", args.fps, size)
            pipe_fps.append(frames / (time.perf_counter() - tic))
    bare, pipe = max(bare_fps), max(pipe_fps)
    gl = os.environ.get("MUJOCO_GL")
    print(f"MUJOCO_GL={gl}, {args.path}, {size[0]}x{size[1]}, {frames} frames, best of {args.repeat}")
    print(f"bare update_scene + render: {bare:6.1f} frames/s")
    print(f"write_video (whole pipeline): {pipe:6.1f} frames/s (includes building the scene and ffmpeg)")
    print(
        f"pipeline / bare = {pipe / bare:.2f} (target >= 0.85: {'met' if pipe / bare >= 0.85 else 'MISSED'})"
    )


if __name__ == "__main__":
    main()
