"""The on-frame overlay: its pixels stay in its boxes, its numbers follow the run's errors, its colour
bar's ticks follow the scale, "auto" picks the documented 1-2-5 step, bad scales are refused, it is
legible at 640x360 and not huge at 1280x720, and videos and stills with it are still whole and atomic."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import imageio
import imageio.v3 as iio
import numpy as np
import pytest

from kr5sim import SimLog, run
from kr5sim.errors import InputError
from kr5sim.viz import Overlay, auto_error_scale, check_error_scale, check_request, parse_error_scale, video
from kr5sim.viz.frames import FrameRenderer
from kr5sim.viz.overlay import DIGITS, _Type, describe, fit_scale, font_px, number
from kr5sim.viz.scene import Scene

SIZE = (640, 360)


@pytest.fixture(scope="module")
def short_run() -> SimLog:
    """The paper's line at 1 m/s with 4 m/s^2 ramps: about 1.3 s simulated."""
    return run("line", speed=1.0, accel=4.0, rate=50, settle=0.1)


def plain(value: int, size: tuple[int, int] = SIZE) -> np.ndarray:
    return np.full((size[1], size[0], 3), value, dtype=np.uint8)


def inside(boxes: list[tuple[int, int, int, int]], shape: tuple[int, ...]) -> np.ndarray:
    """A (rows, cols) mask of the pixels inside any of `boxes` (x0, y0, x1, y1)."""
    mask = np.zeros(shape[:2], dtype=bool)
    for x0, y0, x1, y1 in boxes:
        mask[y0:y1, x0:x1] = True
    return mask


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.any(a != b, axis=-1)


def test_the_overlay_draws_only_in_its_boxes_on_a_rendered_frame(short_run: SimLog) -> None:
    """A rendered frame with and without the overlay differs in thousands of pixels, all inside the
    overlay's boxes (top right: text; bottom left: colour bar), and every box is changed."""
    scene = Scene(short_run, fps=10)
    overlay = Overlay.for_scene(scene, *SIZE, label="A: analytic")
    renderer = FrameRenderer(scene, *SIZE)
    try:
        k = len(scene) // 2
        bare = renderer.render(k)
    finally:
        renderer.close()
    drawn = overlay.apply(bare.copy(), k)
    diff = changed(bare, drawn)
    assert diff.sum() > 5000
    assert not diff[~inside(overlay.boxes, drawn.shape)].any()
    assert len(overlay.boxes) == 2
    for box in overlay.boxes:
        assert diff[inside([box], drawn.shape)].mean() > 0.5  # the translucent box darkens it
    top, bottom = overlay.boxes
    assert (top[1], top[2]) == (overlay.margin, SIZE[0] - overlay.margin)  # the top right corner
    assert (bottom[0], bottom[3]) == (overlay.margin, SIZE[1] - overlay.margin)  # the bottom left
    for x0, y0, x1, y1 in overlay.number_boxes:  # the numbers are in the top box
        assert top[0] <= x0 < x1 <= top[2] and top[1] <= y0 < y1 <= top[3]


def test_the_numbers_follow_the_errors(short_run: SimLog) -> None:
    """Frames whose logged errors differ differ in the number boxes only; the same log with ten times
    the errors (another run, as far as the overlay knows) differs in the error numbers, not the time."""
    scene = Scene(short_run, fps=10)
    overlay = Overlay.for_scene(scene, *SIZE)
    worse = dataclasses.replace(short_run, pos_err_mm=short_run.pos_err_mm * 10 + 1)
    other = Overlay(worse, scene.steps, *SIZE)  # same scale (2 mm): the same colour bar
    time_box, pos_box, ori_box = (inside([b], (SIZE[1], SIZE[0])) for b in overlay.number_boxes)
    k, j = 1, len(scene) // 2
    assert short_run.pos_err_mm[scene.steps[k]] != short_run.pos_err_mm[scene.steps[j]]
    a, b = overlay.apply(plain(128), k), overlay.apply(plain(128), j)
    diff = changed(a, b)
    assert diff[pos_box].sum() > 10 and diff[time_box].sum() > 10
    assert not diff[~(time_box | pos_box | ori_box)].any()
    c = other.apply(plain(128), j)
    diff = changed(b, c)
    assert diff[pos_box].sum() > 10
    assert not diff[~pos_box].any()


def test_the_colour_bar_shows_the_trail_colours_and_its_ticks_follow_the_scale(short_run: SimLog) -> None:
    """The bar runs green -> yellow -> red (the trail's colours); scales of 2 and 0.5 mm differ only in
    the tick labels under the bar."""
    steps = Scene(short_run, fps=10).steps
    two, half = (Overlay(short_run, steps, *SIZE, err_scale=s) for s in (2.0, 0.5))
    a, b = two.apply(plain(128), 0), half.apply(plain(128), 0)
    x0, y0, x1, y1 = two.boxes[1]
    assert two.boxes[1] == half.boxes[1]
    diff = changed(a, b)
    assert diff[y0:y1, x0:x1].sum() > 20 and not diff[: y0 - 1].any()
    rows = np.flatnonzero(diff.any(axis=1))
    bar = a[y0:y1, x0:x1].astype(int)
    r, g = bar[..., 0], bar[..., 1]
    bar_rows = np.flatnonzero(((g > 200) & (r < 60)).any(axis=1))  # the green end
    assert rows.min() > y0 + bar_rows.max()  # the labels are below the bar
    row = bar[bar_rows[len(bar_rows) // 2]]
    coloured = row[(np.abs(row[:, 0] - row[:, 1]) > 30) | (row[:, 0] > 200)]
    assert coloured[0, 1] > 200 and coloured[0, 0] < 60  # green at 0
    assert coloured[-1, 0] > 200 and coloured[-1, 1] < 60  # red at the scale
    mid = coloured[len(coloured) // 2]
    assert mid[0] > 200 and mid[1] > 200 and mid[2] < 60  # yellow at half


@pytest.mark.parametrize(
    ("errors", "scale"),
    [
        ([0.0, 0.03], 0.1),
        ([0.1], 0.1),
        ([0.12], 0.2),
        ([0.21], 0.5),
        ([0.7], 1.0),
        ([2.0], 2.0),
        ([2.01], 5.0),
        ([7.0, np.nan], 10.0),
        ([10.08], 20.0),
        ([51.0, np.inf], 100.0),
        ([], 0.1),
        ([np.nan], 0.1),
    ],
)
def test_auto_is_the_worst_error_rounded_up_to_a_1_2_5_step(errors: list[float], scale: float) -> None:
    assert auto_error_scale(np.array(errors)) == scale


def test_auto_fits_the_run_and_a_comparison_its_worst_run(short_run: SimLog) -> None:
    worst = float(np.nanmax(short_run.pos_err_mm))
    scene = Scene(short_run, fps=10, err_scale="auto")
    assert scene.err_scale == auto_error_scale(short_run.pos_err_mm) >= worst
    assert scene.err_scale / 10 ** math.floor(math.log10(scene.err_scale)) in (1.0, 2.0, 5.0)
    assert Overlay.for_scene(scene, *SIZE).err_scale == scene.err_scale
    assert Scene(short_run, fps=10, err_scale=3).err_scale == 3.0
    worse = dataclasses.replace(short_run, pos_err_mm=short_run.pos_err_mm + 3.3)
    assert fit_scale([short_run, worse], "auto") == 5.0
    assert fit_scale([short_run, worse], 0.25) == 0.25


BAD_SCALES = [0, -1.0, math.nan, math.inf, "AUTO", "2", "fast", "", None, True, [2.0]]


@pytest.mark.parametrize("value", BAD_SCALES, ids=repr)
def test_a_bad_scale_is_refused_naming_error_scale(value: object, short_run: SimLog, tmp_path: Path) -> None:
    """Each refused with InputError(arg="error_scale"), by the check, the scene, check_request and
    write_video / write_still before any file is written."""
    for call in (
        lambda: check_error_scale(value),  # type: ignore[arg-type]
        lambda: Scene(short_run, fps=10, err_scale=value),  # type: ignore[arg-type]
        lambda: check_request((320, 180), error_scale=value, gl=False),  # type: ignore[arg-type]
        lambda: video.write_video(short_run, tmp_path / "v.mp4", error_scale=value),  # type: ignore[arg-type]
        lambda: video.write_still(short_run, tmp_path / "s.png", error_scale=value),  # type: ignore[arg-type]
    ):
        with pytest.raises(InputError) as caught:
            call()
        assert caught.value.arg == "error_scale" and "auto" in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def test_the_command_line_text_of_a_scale_is_parsed_and_checked() -> None:
    assert parse_error_scale("auto") == "auto" and parse_error_scale("2") == 2.0
    assert parse_error_scale("0.25") == 0.25
    for text in ("x", "0", "-1", "nan", "inf", "Auto", ""):
        with pytest.raises(InputError) as caught:
            parse_error_scale(text)
        assert caught.value.arg == "error_scale"


def test_bad_labels_frames_and_steps_are_refused(short_run: SimLog) -> None:
    steps = Scene(short_run, fps=10).steps
    overlay = Overlay(short_run, steps, *SIZE)
    for label in ("two\nlines", 3):
        with pytest.raises(InputError, match="label"):
            Overlay(short_run, steps, *SIZE, label=label)  # type: ignore[arg-type]
        with pytest.raises(InputError, match="label"):
            check_request((320, 180), label=label, gl=False)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="steps"):
        Overlay(short_run, [0, len(short_run.t)], *SIZE)
    with pytest.raises(InputError, match="frame"):
        overlay.apply(plain(0, (320, 180)), 0)
    with pytest.raises(InputError, match="frame"):
        overlay.apply(plain(0).astype(np.float32), 0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="k"):
        overlay.apply(plain(0), len(steps))


def test_the_text_is_legible_at_640x360_and_not_huge_at_1280x720(short_run: SimLog) -> None:
    """At 640x360: 13 px text, digits at least 9 px high, each digit's glyph distinct, and text against
    its box at a WCAG contrast of at least 4.5 on a white and a black frame. At 1280x720 the boxes take
    less of the frame than at 640x360."""
    assert font_px(360) == 13 and font_px(720) == 22 and font_px(90) == 8
    steps = Scene(short_run, fps=10).steps
    overlay = Overlay(short_run, steps, *SIZE)
    x0, y0, x1, y1 = overlay.number_boxes[1]  # the position error
    for background in (0, 255):
        frame = overlay.apply(plain(background), len(steps) - 1)
        field = frame[y0:y1, x0:x1, 0].astype(int)
        box = overlay.boxes[0]
        behind = int(np.median(frame[box[1] : box[3], box[0] : box[2], 0]))  # mostly the box
        text = field > behind + 0.6 * (255 - behind)
        rows = np.flatnonzero(text.any(axis=1))
        assert rows.max() - rows.min() + 1 >= 9
        assert contrast(int(field.max()), behind) >= 4.5
    font = _Type(13)
    glyphs = [font.mask(c, "mono", 8) for c in "0123456789"]
    assert all(np.abs(a - b).sum() > 5 for i, a in enumerate(glyphs) for b in glyphs[i + 1 :])
    assert set(number(v)[0] for v in (0.1234, 12.5, 123.4, 5e6, math.nan)) <= set(DIGITS)

    def area(size: tuple[int, int]) -> float:
        boxes = Overlay(short_run, steps, *size, label="A: analytic").boxes
        return sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in boxes) / (size[0] * size[1])

    assert area((1280, 720)) < area((640, 360)) < 0.25


def contrast(a: int, b: int) -> float:
    """WCAG contrast ratio of two grey levels (sRGB, 0..255)."""

    def luminance(v: int) -> float:
        c = v / 255
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    hi, lo = sorted((luminance(a), luminance(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


def test_the_set_up_lines_come_from_the_summary(short_run: SimLog) -> None:
    lines = describe(short_run.summary)
    assert lines == ["planner analytic / first3", "ctrl precomputed", "servo pd-id \u00b7 50 Hz"]
    assert describe({"planner": "jacobian"}) == ["planner jacobian"]


@pytest.mark.parametrize("size", [(16, 16), (160, 90), (1920, 1080)])
def test_any_frame_size_takes_an_overlay(short_run: SimLog, size: tuple[int, int]) -> None:
    """Clipped to small frames, whole on large ones; it never writes outside the frame."""
    steps = Scene(short_run, fps=10).steps
    overlay = Overlay(short_run, steps, *size, label="a long label " * 6)
    frame = overlay.apply(plain(128, size), 0)
    assert frame.shape == (size[1], size[0], 3) and changed(frame, plain(128, size)).any()
    for x0, y0, x1, y1 in overlay.boxes + overlay.number_boxes:
        assert 0 <= x0 <= x1 <= size[0] and 0 <= y0 <= y1 <= size[1]


def test_a_still_with_and_without_the_overlay_differs_only_in_its_boxes(
    short_run: SimLog, tmp_path: Path
) -> None:
    """PNG stills (lossless): the overlay's pixels, and nothing else, differ; nothing else is left."""
    with_text = iio.imread(video.write_still(short_run, tmp_path / "a.png", label="A: analytic"))
    without = iio.imread(video.write_still(short_run, tmp_path / "b.png", overlay=False))
    boxes = Overlay.for_scene(Scene(short_run, to_end=True), *SIZE, label="A: analytic").boxes
    diff = changed(with_text, without)
    assert diff.sum() > 5000 and not diff[~inside(boxes, diff.shape)].any()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png"]


def test_a_video_with_the_overlay_has_every_frame_and_shows_it(short_run: SimLog, tmp_path: Path) -> None:
    """duration x fps frames (+-1) of the size asked; the top-right box is darker than the same video
    without the overlay; only the MP4s are left in the folder."""
    size = (320, 180)
    a = video.write_video(short_run, tmp_path / "a.mp4", fps=10, size=size, error_scale="auto", label="A")
    b = video.write_video(short_run, tmp_path / "b.mp4", fps=10, size=size, overlay=False)
    frames = [decode(p) for p in (a, b)]
    count = len(Scene(short_run, fps=10))
    assert len(frames[0]) == len(frames[1]) == count
    assert all(f.shape == (180, 320, 3) for f in frames[0])
    x0, y0, x1, y1 = Overlay(short_run, Scene(short_run, fps=10).steps, *size).boxes[0]
    for lit, bare in zip(*frames, strict=True):
        assert np.abs(lit.astype(int) - bare.astype(int))[y0:y1, x0:x1].mean() > 10
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4", "b.mp4"]


def decode(path: Path) -> list[np.ndarray]:
    with imageio.get_reader(path, format="ffmpeg") as reader:
        return [frame for frame in reader]


def test_each_frame_shows_its_own_steps_numbers(short_run: SimLog) -> None:
    """Frame k's time and errors are the log's at the step shown at k / fps (the last step at or
    before that time), and the number drawn is the one of frame k: the same text gives the same
    pixels, another text other pixels."""
    scene = Scene(short_run, 30)
    overlay = Overlay.for_scene(scene, *SIZE)
    for k in (0, len(scene) // 3, len(scene) - 1):
        step = scene.steps[k]
        assert short_run.t[step] <= k / 30 + 1e-9 and (
            step + 1 == len(short_run.t) or short_run.t[step + 1] > k / 30 + 1e-9
        )
        texts = [field.texts[k].strip() for field in overlay.fields]
        assert texts == [
            number(short_run.t[step]),
            number(short_run.pos_err_mm[step]),
            number(short_run.ori_err_deg[step]),
        ]
    x0, y0, x1, y1 = overlay.number_boxes[1]  # the position error
    by_text: dict[str, np.ndarray] = {}
    for k in range(len(scene)):
        drawn = overlay.apply(plain(90), k)[y0:y1, x0:x1]
        text = overlay.fields[1].texts[k]
        if text in by_text:
            np.testing.assert_array_equal(drawn, by_text[text])
        by_text[text] = drawn
    images = list(by_text.values())
    assert len(images) > 3 and all(np.any(a != b) for a, b in itertools.pairwise(images))
