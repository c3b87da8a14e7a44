"""Benchmark the video pipeline against a bare update_scene + render loop at the same size.

Run:  .venv/bin/python benchmarks/bench_render.py [--size 640x360] [--fps 30] [--repeat 3] [--path circle]
      [--smoke]
(--smoke: --size 160x90 --fps 5 --repeat 1 --path line)

Both render the same render scene (the paper's circle or line, its trail and target, `kr5sim run`
defaults) with the same camera and settings, in the same process: the bare loop is MuJoCo's own
`Renderer` (update_scene + render of the whole scene) called as many times as the run has frames, on
one mid-run state (half the trail drawn), keeping nothing; the pipeline is `video.write_video` (the
render scene built, frames placed at k / fps, the static background drawn once and the moving part
per frame, H.264 encoding by ffmpeg fed from a writer thread, the file read back, atomic file; the
process's GL context reused after the first repeat). Prints frames/s of both and their ratio (target
>= 0.9). MUJOCO_GL picks the backend (unset: egl, else osmesa, as kr5sim chooses).
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

import _common
import mujoco

from kr5sim import run
from kr5sim.viz import video
from kr5sim.viz.scene import DEFAULT_CAMERA, STATIC_GROUP, Scene, parse_size


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--path", default="circle", choices=("line", "circle"))
    args = _common.parse(parser, size="160x90", fps=5.0, repeat=1, path="line")
    _common.require_rendering()
    size = parse_size(args.size)
    log = run(args.path)
    scene = Scene(log, args.fps)
    frames = len(scene)
    bare_fps, pipe_fps = [], []
    option = mujoco.MjvOption()
    option.geomgroup[STATIC_GROUP] = 1  # the floor and the path
    camera = scene.model.camera(DEFAULT_CAMERA).id
    for _ in range(args.repeat):
        renderer = mujoco.Renderer(scene.model, size[1], size[0], max_geom=scene.model.ngeom + 500)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        scene.set_frame(frames // 2)  # a mid-run state, half the trail drawn
        renderer.update_scene(scene.data, camera=camera, scene_option=option)
        renderer.render()  # warm up the context
        tic = time.perf_counter()
        for _ in range(frames):
            renderer.update_scene(scene.data, camera=camera, scene_option=option)
            renderer.render()
        bare_fps.append(frames / (time.perf_counter() - tic))
        renderer.close()
        with tempfile.TemporaryDirectory() as tmp:
            tic = time.perf_counter()
            video.write_video(log, Path(tmp) / "line.mp4", args.fps, size)
            pipe_fps.append(frames / (time.perf_counter() - tic))
    bare, pipe = max(bare_fps), max(pipe_fps)
    gl = os.environ.get("MUJOCO_GL")
    print(f"MUJOCO_GL={gl}, {args.path}, {size[0]}x{size[1]}, {frames} frames, best of {args.repeat}")
    print(f"bare update_scene + render (mujoco.Renderer): {bare:6.1f} frames/s")
    print(f"write_video (whole pipeline): {pipe:6.1f} frames/s (includes building the scene and ffmpeg)")
    print(f"pipeline / bare = {pipe / bare:.2f} (target >= 0.9: {'met' if pipe / bare >= 0.9 else 'MISSED'})")


if __name__ == "__main__":
    main()
