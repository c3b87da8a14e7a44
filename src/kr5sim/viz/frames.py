"""Frames of a render scene off screen: `FrameRenderer`, on this process's GL context for the size.

A frame is the static background (the floor, the desired path and the sky: `Scene.static_ids`, in
`STATIC_GROUP`), drawn once per renderer, overlaid wherever it is nearer by the moving part (the arm,
the target and the trail), drawn each frame. That gives the pixels of drawing everything each frame
(opaque geoms, fixed-function lighting, no shadows or reflections; a tie in depth goes to the moving
part, which comes after the background in the scene's order too), 3-4x faster with Mesa's software
renderer (17 against 5 ms a frame on the paper's circle). A scene whose camera or lights move, or
with translucent geoms, is drawn whole every frame. The first frame is drawn whole too: MuJoCo places
a new render scene's headlight from the camera of the scene's previous update, so the first frame
of a scene is lit slightly differently (by one level in a few dozen pixels), as it always was.
"""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import RenderError
from kr5sim.viz import gl as _gl
from kr5sim.viz.scene import DEFAULT, STATIC_GROUP, Camera, Scene, camera_id, check_size

FONT_SCALE = mujoco.mjtFontScale.mjFONTSCALE_150  # mujoco.Renderer's (no text is drawn)
ALL = mujoco.mjtCatBit.mjCAT_ALL
MOVING_GROUPS = (0, 1, 2)  # MuJoCo's default visible groups: the arm's visual geoms, the trail, the target
View = tuple[mujoco.MjvScene, mujoco.MjvOption]


class FrameRenderer:
    """Frames of a `Scene`, with a clear error when no GL context can be made. The GL context is the
    process's one for the size (`gl.context`), so renderers made one after the other share it; only
    MuJoCo's render context (buffers, textures) is made per renderer."""

    def __init__(self, scene: Scene, width: int, height: int, camera: Camera = DEFAULT) -> None:
        check_size(scene.model, width, height)
        if _gl.problem:
            raise RenderError(_gl.problem)
        self.scene, self.width, self.height = scene, width, height
        model = scene.model
        try:
            self.gl = _gl.context(width, height)
            self.gl.make_current()
            self.context: mujoco.MjrContext | None = mujoco.MjrContext(model, FONT_SCALE)
        except Exception as exc:  # EGL/OSMesa initialisation: the library raises many kinds
            other = "osmesa" if _gl.backend() == "egl" else "egl"
            raise RenderError(
                f"could not open an off-screen OpenGL context with MUJOCO_GL={_gl.backend()} ({exc}); "
                f"try MUJOCO_GL={other}, or {_gl.INSTALL_HINT}"
            ) from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # as mujoco.Renderer: reversed z
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.camera = _camera(model, camera)
        self.whole = _view(model, (*MOVING_GROUPS, STATIC_GROUP), sky=True)
        self.moving = _view(model, MOVING_GROUPS, sky=False)
        self.layered = _still_background(model, self.camera)
        self.background: tuple[NDArray[np.uint8], NDArray[np.float32]] | None = None

    def render(self, k: int) -> NDArray[np.uint8]:
        """Frame k as (height, width, 3) uint8 (a new array each time: the caller may keep it)."""
        if self.context is None:
            raise RenderError("this FrameRenderer is closed")
        self.scene.set_frame(k)
        self.gl.make_current()
        # the GL context is shared with the process's other renderers of this size: bind this one's
        # off-screen buffer (the last renderer made, or used, has its own bound)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        if self.background is None:
            whole = self._draw(self.whole)
            if self.layered:
                self.background = self._draw_background()
            return whole[::-1]  # OpenGL's rows run bottom up
        color, depth = self._draw_with_depth(self.moving)
        back_color, back_depth = self.background
        near = (depth >= back_depth) & (depth > 0)  # reversed z: larger is nearer, 0 is nothing drawn
        frame: NDArray[np.uint8] = np.where(near[..., None], color, back_color)[::-1]
        return frame

    def geoms(self, k: int) -> NDArray[np.int_]:
        """Which geom of the scene's model frame k shows at each pixel, (height, width) (-1: none, or
        the floor and the path, which are not drawn): MuJoCo's segmentation drawing of the moving part
        (the arm, the trail and the target), from the renderer's camera."""
        if self.context is None:
            raise RenderError("this FrameRenderer is closed")
        self.scene.set_frame(k)
        self.gl.make_current()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        view, option = _view(self.scene.model, MOVING_GROUPS, sky=False)
        view.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = view.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        colour = self._draw((view, option)).astype(np.int_)
        segment = colour[..., 0] + colour[..., 1] * 256 + colour[..., 2] * 65536  # 0: nothing drawn
        ids = np.full(view.ngeom + 1, -1, dtype=np.int_)
        for g in view.geoms[: view.ngeom]:
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                ids[g.segid + 1] = g.objid
        out: NDArray[np.int_] = ids[np.minimum(segment, view.ngeom)][::-1]
        return out

    def frames(self) -> Iterator[NDArray[np.uint8]]:
        """Every frame of the scene, in order."""
        for k in range(len(self.scene)):
            yield self.render(k)

    def _draw_background(self) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
        """The static background; both scenes are updated once first, so that their headlight sits
        where the whole scene's does from its second frame on."""
        background = _view(self.scene.model, (STATIC_GROUP,), sky=True)
        for view in (background, self.moving):
            self._update(view)
        return self._draw_with_depth(background)

    def _update(self, view: View) -> None:
        mujoco.mjv_updateScene(self.scene.model, self.scene.data, view[1], None, self.camera, ALL, view[0])

    def _draw(self, view: View, depth: NDArray[np.float32] | None = None) -> NDArray[np.uint8]:
        """Update and draw `view`: its pixels, rows bottom up (its depth buffer into `depth`)."""
        assert self.context is not None
        self._update(view)
        mujoco.mjr_render(self.rect, view[0], self.context)
        color = np.empty((self.height, self.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(color, depth, self.rect, self.context)
        return color

    def _draw_with_depth(self, view: View) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
        depth = np.empty((self.height, self.width), dtype=np.float32)
        return self._draw(view, depth), depth

    def close(self) -> None:
        """Free the render context (the GL context stays for the next renderer)."""
        if self.context is not None:
            self.gl.make_current()
            self.context.free()
            self.context = None


def _view(model: mujoco.MjModel, groups: tuple[int, ...], sky: bool) -> View:
    """A render scene showing the geom groups `groups` (and the sky, if `sky`): no shadows, reflections."""
    view = mujoco.MjvScene(model, maxgeom=model.ngeom + 500)
    view.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    view.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    view.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = int(sky)
    option = mujoco.MjvOption()
    option.geomgroup[:] = [int(g in groups) for g in range(len(option.geomgroup))]
    return view, option


def _camera(model: mujoco.MjModel, camera: Camera) -> mujoco.MjvCamera:
    out = mujoco.MjvCamera()
    if camera.name is not None:
        out.type = mujoco.mjtCamera.mjCAMERA_FIXED
        out.fixedcamid = camera_id(model, camera.name)
    else:
        out.type = mujoco.mjtCamera.mjCAMERA_FREE
        out.azimuth, out.elevation, out.distance = camera.azimuth, camera.elevation, camera.distance
        out.lookat[:] = camera.lookat
    return out


def _still_background(model: mujoco.MjModel, camera: mujoco.MjvCamera) -> bool:
    """Whether the background can be drawn once: the camera and the lights are fixed in the world and
    no visible geom or material is translucent (alpha strictly between 0 and 1)."""
    fixed = mujoco.mjtCamLight.mjCAMLIGHT_FIXED
    if camera.type == mujoco.mjtCamera.mjCAMERA_FIXED:
        cam = camera.fixedcamid
        if model.cam_bodyid[cam] != 0 or model.cam_mode[cam] != fixed:
            return False
    if np.any(model.light_bodyid != 0) or np.any(model.light_mode != fixed):
        return False
    shown = np.isin(model.geom_group, (*MOVING_GROUPS, STATIC_GROUP))
    alpha = np.concatenate([model.geom_rgba[shown, 3], model.mat_rgba[:, 3]])
    return not np.any((alpha > 0) & (alpha < 1))
