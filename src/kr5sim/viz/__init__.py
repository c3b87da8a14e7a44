"""Rendering: the OpenGL backend chosen before mujoco is imported (`gl`), the render scene of a run
(`scene`: path, trail, target, cameras) and its videos and stills (`video`)."""

from kr5sim.viz import gl

gl.configure()  # before mujoco is imported below: mujoco reads MUJOCO_GL on import

from kr5sim.viz.scene import DEFAULT_CAMERA, DEFAULT_FPS, DEFAULT_SIZE, Camera, Scene, parse_size
from kr5sim.viz.video import check_request, write_still, write_video

__all__ = [
    "DEFAULT_CAMERA",
    "DEFAULT_FPS",
    "DEFAULT_SIZE",
    "Camera",
    "Scene",
    "check_request",
    "gl",
    "parse_size",
    "write_still",
    "write_video",
]
