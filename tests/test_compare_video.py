"""Several runs in one video (`kr5sim.viz.compare_video`) and the render scene's compared arms
(`Scene(..., ghosts=...)`): each arm where its own log has it (MuJoCo's kinematics of the scene against
the logged end-effector), panes that are the runs' own frames, one error scale, refusals."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from kr5sim import InputError, run
from kr5sim.viz import Scene, encode_comparison, video_size, write_comparison_video
from kr5sim.viz.frames import FrameRenderer
from kr5sim.viz.overlay import Overlay, auto_error_scale
from kr5sim.viz.scene import GHOST_ALPHA

PANE = (320, 180)


@pytest.fixture(scope="module")
def runs() -> tuple[object, object]:
    analytic = run("line", speed=1.0)
    jacobian = run("line", speed=1.0, planner="jacobian", rate=10, max_error_mm=None, settle=1.0)
    return analytic, jacobian


def test_ghost_arms_follow_their_own_logs(runs: tuple[object, object]) -> None:
    analytic, jacobian = runs
    scene = Scene(analytic, 30, ghosts=[jacobian])
    assert scene.times[-1] == pytest.approx(np.floor(jacobian.t[-1] * 30) / 30)  # the longer run's frames
    site = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_SITE, "ghost1_ee")
    ee = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_SITE, "ee")
    for k in (0, len(scene) // 2, len(scene) - 1):
        scene.set_frame(k)
        ghost_step, step = scene.ghost_steps[0][k], scene.steps[k]
        np.testing.assert_allclose(scene.data.site_xpos[site], jacobian.ee_pos[ghost_step], atol=1e-9)
        np.testing.assert_allclose(scene.data.site_xpos[ee], analytic.ee_pos[step], atol=1e-9)
    assert scene.steps[-1] == len(analytic.t) - 1  # the shorter run holds its last step
    ghost_geoms = [
        g
        for g in range(scene.model.ngeom)
        if scene.model.body(scene.model.geom_bodyid[g]).name.startswith("ghost1_")
    ]
    assert ghost_geoms and np.all(scene.model.geom_rgba[ghost_geoms, 3] == GHOST_ALPHA)
    assert len(scene.trails) == 2 and len(scene.trails[1]) == len(scene.trails[0])


def test_one_error_scale_fitted_to_the_worst_run(runs: tuple[object, object]) -> None:
    analytic, jacobian = runs
    worst = auto_error_scale(jacobian.pos_err_mm)
    assert Scene(analytic, 30, "auto", ghosts=[jacobian]).err_scale == worst
    assert Scene(analytic, 30, "auto").err_scale < worst


def test_side_by_side_panes_are_the_runs_frames(runs: tuple[object, object], tmp_path: Path) -> None:
    """Each half of the side-by-side video is its run's frame (with its overlay): the left half's
    pixels equal a frame rendered from that run alone, away from the overlay's boxes."""
    analytic, jacobian = runs
    target = write_comparison_video([analytic, jacobian], ["A", "B"], tmp_path / "c.mp4", fps=10, size=PANE)
    frames = iio.imread(target)
    scene = Scene(jacobian, 10, "auto", ghosts=[])
    assert frames.shape[1:] == (PANE[1], 2 * PANE[0], 3) == (*video_size(2, "side", PANE)[::-1], 3)
    assert len(frames) == len(scene)  # the longer run's frames; the shorter holds its last
    k, scale = len(frames) * 3 // 4, float(auto_error_scale(jacobian.pos_err_mm))
    alone = [_frame(Scene(log, 10, scale), k) for log in runs]  # each run's frame k, rendered alone
    clear = np.ones(PANE[::-1], dtype=bool)  # away from the overlay's boxes
    for x0, y0, x1, y1 in Overlay(analytic, Scene(analytic, 10).steps, *PANE, label="A").boxes:
        clear[y0:y1, x0:x1] = False
    assert clear.mean() > 0.5

    def off(pane: np.ndarray, frame: np.ndarray) -> float:  # H.264 in yuv420p blurs colour edges
        return float(np.abs(pane.astype(int) - frame).max(axis=2)[clear].mean())

    left, right = frames[k, :, : PANE[0]], frames[k, :, PANE[0] :]
    assert off(left, alone[0]) < 5 and off(right, alone[1]) < 5
    assert off(left, alone[0]) < off(left, alone[1]) and off(right, alone[1]) < off(right, alone[0])


def _frame(scene: Scene, k: int) -> np.ndarray:
    renderer = FrameRenderer(scene, *PANE)
    try:
        renderer.render(0)
        return renderer.render(k).astype(int)
    finally:
        renderer.close()


def test_overlaid_video_draws_the_second_arm(runs: tuple[object, object], tmp_path: Path) -> None:
    analytic, jacobian = runs
    target = write_comparison_video(
        [analytic, jacobian], ["A", "B"], tmp_path / "o.mp4", "overlay", fps=10, size=PANE
    )
    frames = iio.imread(target)
    assert frames.shape[1:] == (PANE[1], PANE[0], 3)
    alone = FrameRenderer(Scene(analytic, 10, float(auto_error_scale(jacobian.pos_err_mm))), *PANE)
    try:
        k = len(frames) // 2
        expected = alone.render(k).astype(int)
    finally:
        alone.close()
    differs = np.abs(frames[k].astype(int) - expected).max(axis=2) > 40
    differs[:60] = False  # the overlays' text boxes
    assert differs.sum() > 100  # the translucent arm and its trail


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ({"labels": ["A"]}, "give 2 to 4 runs and a label each"),
        ({"layout": "stacked"}, "must be one of side, overlay"),
        ({"error_scale": -1.0}, "error"),
    ],
)
def test_refusals(runs: tuple[object, object], tmp_path: Path, args: dict[str, object], says: str) -> None:
    options = {"labels": ["A", "B"], **args}
    with pytest.raises(InputError, match=says):
        encode_comparison(list(runs), path=tmp_path / "x.mp4", **options)  # type: ignore[arg-type]
    assert not (tmp_path / "x.mp4").exists()


@pytest.mark.parametrize("count", [3, 4])
def test_three_in_a_row_four_in_a_grid(count: int, tmp_path: Path) -> None:
    logs = [run("line", speed=1.0, rate=rate, settle=0.1) for rate in (10.0, 20.0, 30.0, 40.0)[:count]]
    labels = [f"{len(log)}" for log in logs]
    target = write_comparison_video(logs, labels, tmp_path / "c.mp4", fps=5, size=PANE)
    frames = iio.imread(target)
    rows, cols = (2, 2) if count == 4 else (1, 3)
    assert frames.shape[1:] == (rows * PANE[1], cols * PANE[0], 3)
    assert (
        frames[:, : PANE[1], : PANE[0]].std() > 10 and frames[:, -PANE[1] :, -PANE[0] :].std() > 10
    )  # panes drawn


def test_overlay_takes_two_runs(runs: tuple[object, object], tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"overlays two runs .* use side for 3 or 4"):
        encode_comparison([*runs, runs[0]], ["A", "B", "C"], tmp_path / "x.mp4", "overlay")


def test_a_video_larger_than_players_decode_is_refused(runs: tuple[object, object], tmp_path: Path) -> None:
    with pytest.raises(InputError, match="make a 4200x1080 video, more than 3840x2160") as info:
        encode_comparison([*runs, runs[0]], ["A", "B", "C"], tmp_path / "x.mp4", size=(1400, 1080))
    assert info.value.arg == "size" and not (tmp_path / "x.mp4").exists()
