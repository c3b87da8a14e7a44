"""What the frames show, checked on the pixels: the overlay never covers the arm in the paper's videos
(MuJoCo's segmentation drawing of the arm over every frame), the desired path is a wide dashed line
the trail does not hide, the paper's videos fit their trails' colours to each run, and `kr5sim
view`'s starting camera frames the whole arm and path (off screen, no display needed)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from kr5sim import SimLog, run
from kr5sim.app import paper
from kr5sim.experiment import run as run_sim
from kr5sim.viz import DEFAULT_FPS, DEFAULT_SIZE, Overlay, auto_error_scale, viewer
from kr5sim.viz.frames import FrameRenderer
from kr5sim.viz.scene import DEFAULT, Camera, Scene
from kr5sim.viz.scene_geoms import PATH_DASH, PATH_GAP, dashes, path_points


def arm_geoms(scene: Scene) -> np.ndarray:
    """The ids of the arm's geoms (every body but the world and the target's)."""
    model = scene.model
    return np.flatnonzero((model.geom_bodyid != 0) & (model.geom_bodyid != model.body("target").id))


def inside(boxes: list[tuple[int, int, int, int]], shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    for x0, y0, x1, y1 in boxes:
        mask[y0:y1, x0:x1] = True
    return mask


@pytest.mark.slow
def test_the_overlay_never_covers_the_arm_in_the_papers_videos() -> None:
    """Every frame of the paper's four videos (line and circle, analytic and Jacobian, as `kr5sim
    paper` renders them): the arm's pixels (MuJoCo's segmentation of its geoms at the default camera)
    stay clear of the overlay's boxes, by a margin."""
    width, height = DEFAULT_SIZE
    margin = 16  # [px] the boxes grown by this on every side
    arm_seen = np.zeros((height, width), dtype=bool)
    near = np.zeros((height, width), dtype=bool)
    for name, planner in paper.VIDEO_RUNS:
        scene = Scene(run_sim(name, planner=planner), DEFAULT_FPS, paper.VIDEO_ERROR_SCALE)
        overlay = Overlay.for_scene(scene, width, height, f"{name}, {planner}")
        grown = [
            (max(x0 - margin, 0), max(y0 - margin, 0), x1 + margin, y1 + margin)
            for x0, y0, x1, y1 in overlay.boxes
        ]
        near |= inside(grown, (height, width))
        renderer = FrameRenderer(scene, width, height)
        try:
            ids = arm_geoms(scene)
            for k in range(len(scene)):
                arm_seen |= np.isin(renderer.geoms(k), ids)
        finally:
            renderer.close()
    assert arm_seen.sum() > 10_000  # the arm is there, in many places
    assert not (arm_seen & near).any()


def test_segmentation_finds_the_arm_where_the_frame_shows_it(short_run: SimLog) -> None:
    """`FrameRenderer.geoms` names the arm's geoms where the frame's pixels are the arm's orange, and
    nothing where the sky is."""
    scene = Scene(short_run, fps=5)
    renderer = FrameRenderer(scene, 320, 180)
    try:
        k = len(scene) // 2
        frame, ids = renderer.render(k).astype(int), renderer.geoms(k)
    finally:
        renderer.close()
    arm = np.isin(ids, arm_geoms(scene))
    r, g, b = frame[..., 0], frame[..., 1], frame[..., 2]
    orange = (r > 140) & (g > 0.25 * r) & (g < 0.65 * r) & (b < 0.25 * r)
    assert orange.sum() > 300
    assert arm[orange].mean() > 0.95
    assert (ids[:5] == -1).all()  # the top rows: sky


@pytest.fixture(scope="module")
def short_run() -> SimLog:
    """The paper's line at 1 m/s with 4 m/s^2 ramps (analytic: the trail lies on the path)."""
    return run("line", speed=1.0, accel=4.0, rate=50, settle=0.1)


def project(scene: Scene, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (n, 2) of world points [m] in the scene's `overview` camera."""
    import mujoco

    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    cam = scene.model.camera("overview").id
    pos, rot = data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3)
    local = (points - pos) @ rot
    focal = (height / 2) / np.tan(np.radians(scene.model.cam_fovy[cam]) / 2)
    return np.stack(
        [width / 2 + focal * local[:, 0] / -local[:, 2], height / 2 - focal * local[:, 1] / -local[:, 2]],
        axis=1,
    )


def colour_masks(frame: np.ndarray) -> dict[str, np.ndarray]:
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    return {"blue": (b > r + 90) & (b > g + 30) & (b > 150), "green": (g > r + 60) & (g > b + 60)}


def test_the_path_is_a_wide_dashed_line_the_trail_does_not_hide(short_run: SimLog) -> None:
    """At the default camera and size: the path's blue covers at least 1.2 px per pixel of its length
    before the run (the 2 mm hairline it replaced: 0.47), is still there (>= 80 %) once the trail has
    covered the whole path (the hairline: none left), and the trail's green shows in the dashes' gaps,
    next to the path."""
    width, height = DEFAULT_SIZE
    scene = Scene(short_run, fps=10)
    renderer = FrameRenderer(scene, width, height)
    try:
        first, last = (colour_masks(renderer.render(k)) for k in (0, len(scene) - 1))
    finally:
        renderer.close()
    ends = project(scene, path_points(short_run.path), width, height)
    length_px = float(np.linalg.norm(np.diff(ends, axis=0), axis=1).sum())
    assert first["blue"].sum() / length_px >= 1.2  # blue pixels per pixel of path: its width, dashed
    assert last["blue"].sum() >= 0.8 * first["blue"].sum()
    along = project(scene, short_run.desired_pos[:: max(1, len(short_run) // 80)], width, height)
    near_green = 0
    for u, v in along:
        near_green += bool(last["green"][int(v) - 3 : int(v) + 4, int(u) - 3 : int(u) + 4].any())
    assert near_green >= 0.5 * len(along)
    assert last["green"].sum() > 40


@pytest.mark.parametrize("length", [0.0, 0.02, 0.3, 1.0])
def test_dashes_start_and_end_on_the_path_and_leave_gaps(length: float) -> None:
    """A straight path's dashes begin at its start and end at its end, alternate with gaps of about
    PATH_GAP, and cover about dash / (dash + gap) of it (a short path is one dash, a point a dot)."""
    points = np.array([[0.0, 0.0, 1.0], [length, 0.0, 1.0]])
    pieces = dashes(points)
    starts, ends = np.array([a[0] for a, _ in pieces]), np.array([b[0] for _, b in pieces])
    assert starts[0] == 0.0 and math.isclose(ends[-1], length)
    assert (ends >= starts).all() and (starts[1:] > ends[:-1]).all()
    if length >= 0.3:
        gaps = starts[1:] - ends[:-1]
        assert np.allclose(gaps, gaps[0]) and 0.7 * PATH_GAP < gaps[0] < 1.4 * PATH_GAP
        share = float((ends - starts).sum()) / length
        assert math.isclose(share, PATH_DASH / (PATH_DASH + PATH_GAP), rel_tol=0.2)
    else:
        assert len(pieces) == 1


def test_a_curved_dash_follows_the_polyline() -> None:
    """A dash across a corner of the polyline is split at the corner: every piece lies on the polyline."""
    points = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.1, 0.0]])
    for a, b in dashes(points, dash=0.15, gap=0.05):
        for p in (a, b):
            assert min(abs(p[1]), abs(p[0] - 0.1)) < 1e-12


def test_the_papers_videos_fit_the_trail_to_each_run(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """`kr5sim paper` renders each video with the "auto" scale: the Jacobian circle's trail runs to
    20 mm (its 10 mm drift is yellow, not solid red as at 2 mm)."""
    import kr5sim.viz

    seen: dict[str, Any] = {}

    def fake(log: SimLog, path: Path, **options: Any) -> None:
        seen.update(options, log=log)
        Path(path).write_bytes(b"a video")

    monkeypatch.setattr(kr5sim.viz, "encode_video", fake)
    key, video = paper._render_one(("circle", "jacobian", str(tmp_path / "v.mp4"), "circle_jacobian.mp4", ""))
    assert seen["error_scale"] == "auto" == paper.VIDEO_ERROR_SCALE
    assert auto_error_scale(seen["log"].pos_err_mm) == 20.0
    assert key == "circle_jacobian" and video["file"] == "circle_jacobian.mp4"


FAST = {"speed": 1.0, "accel": 4.0, "rate": 50, "settle": 0.1}
VIEWS = [
    pytest.param("line", FAST, id="line"),
    pytest.param("circle", FAST, id="circle"),
    pytest.param(
        "examples/pick_and_place.toml", {"settle": 0.1}, id="pick_and_place", marks=pytest.mark.slow
    ),
]


@pytest.mark.parametrize(("path", "options"), VIEWS)
@pytest.mark.slow
def test_the_viewers_start_camera_frames_the_whole_arm_and_path(path: str, options: dict[str, Any]) -> None:
    """At the window shapes 16:9, 4:3 and 1:1, from the view `kr5sim view` starts with (the default
    `overview` camera's direction): the arm's pixels over the whole run (segmentation, off screen)
    touch no edge of the image and every point of the desired path projects inside it."""
    root = Path(__file__).resolve().parents[1]
    log = run(str(root / path) if path.endswith(".toml") else path, **options)
    scene = Scene(log, viewer.FPS, to_end=True)
    scene.model.geom_group[scene.static_ids] = 0  # as the viewer shows them
    points = viewer.framing(scene.model, scene.data, len(scene), scene.set_frame)
    ids = arm_geoms(scene)
    for width, height in ((320, 180), (240, 180), (180, 180)):
        az, el, dist, look = viewer._view_point(scene.model, DEFAULT, points, width / height)
        renderer = FrameRenderer(scene, width, height, Camera(None, az, el, dist, tuple(look)))
        arm = np.zeros((height, width), dtype=bool)
        try:
            for k in range(0, len(scene), 10):
                arm |= np.isin(renderer.geoms(k), ids)
        finally:
            renderer.close()
        assert arm.sum() > 500
        assert not (arm[0].any() or arm[-1].any() or arm[:, 0].any() or arm[:, -1].any())
        uv = free_projection(scene, (az, el, dist, look), path_points(log.path), width, height)
        assert (uv >= 0).all() and (uv[:, 0] < width).all() and (uv[:, 1] < height).all()


def free_projection(scene: Scene, view: Any, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (n, 2) of world points [m] in MuJoCo's free camera (azimuth, elevation [deg],
    distance [m], lookat [m]) at the model's field of view."""
    az, el, dist, look = (math.radians(view[0]), math.radians(view[1]), view[2], np.asarray(view[3]))
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - (look - dist * forward)
    depth = rel @ forward
    focal = (height / 2) / math.tan(math.radians(scene.model.vis.global_.fovy) / 2)
    return np.stack(
        [width / 2 + focal * (rel @ right) / depth, height / 2 - focal * (rel @ up) / depth], axis=1
    )


def test_the_text_box_goes_to_the_corner_asked(short_run: SimLog) -> None:
    """The text's box is at the top right by default and at the top left with corner="left" (the left
    one of two overlays on one frame), the same size; another corner is refused."""
    from kr5sim.errors import InputError

    steps = Scene(short_run, fps=5).steps
    right, left = (Overlay(short_run, steps, *DEFAULT_SIZE, label="A", corner=c) for c in ("right", "left"))
    (rx0, ry0, rx1, ry1), (lx0, ly0, lx1, ly1) = right.boxes[0], left.boxes[0]
    assert rx1 == DEFAULT_SIZE[0] - right.margin and lx0 == left.margin and ry0 == ly0 == right.margin
    assert (rx1 - rx0, ry1 - ry0) == (lx1 - lx0, ly1 - ly0) and right.boxes[1] == left.boxes[1]
    assert all(lx0 <= x0 and x1 <= lx1 for x0, _, x1, _ in left.number_boxes)
    with pytest.raises(InputError, match="corner"):
        Overlay(short_run, steps, *DEFAULT_SIZE, corner="bottom")
