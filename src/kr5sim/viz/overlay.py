"""Text and a colour bar drawn over each frame of a run's video (`Overlay`), and the trail's error
colours and scale (`error_colours`; `fit_scale`: a number of mm, or "auto").

Top right, in a translucent box: a label in bold (optional), the planner (/ criterion), controller,
servo and rate (the log's summary), and per frame the time [s], position [mm] and orientation [deg]
errors at its logged step. Bottom left: the trail's colours, 0 to the scale [mm]. Both corners stay
clear of the arm at the scene's `overview` camera (the set-up is three short lines, so the box is
narrow: at 640x360 the arm never comes within 40 px of it on the paper's line and circle). Text: DejaVu Sans,
`font_px` high. Boxes, fixed text and bar are rasterised once (Agg); per frame only the boxes' pixels
are blended and the numbers put together from a glyph atlas (0.1 ms a frame at 640x360).

"auto" scale: the run's largest finite position error (`log.pos_err_mm`, every logged step) rounded up
to the next 1-2-5 step (0.1, 0.2, 0.5, 1, 2, 5, 10, ... mm), at least AUTO_FLOOR_MM (0.1 mm).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance
from kr5sim.checks import size as check_size
from kr5sim.errors import InputError
from kr5sim.sim import SimLog

Frame = NDArray[np.uint8]
Mask = NDArray[np.float32]  # coverage 0..1

ERR_SCALE_MM = 2.0  # trail colour: green at 0, red at this error and above
"""The trail's colour scale: green at 0, red at this error and above [mm]."""
AUTO_SCALE = "auto"
"""The `error_scale` of a video or still fitted to the run (`auto_error_scale`: the largest position
error rounded up to a 1-2-5 step [mm], at least `AUTO_FLOOR_MM`)."""
AUTO_FLOOR_MM = 0.1  # the smallest error_scale "auto" picks [mm]
FONT_PX, FONT_ROWS, FONT_POWER, MIN_FONT_PX = 13, 360, 0.75, 8  # text [px]: 13 (rows / 360) ** 0.75, >= 8
BOX_RGB, BOX_ALPHA = (16.0, 18.0, 24.0), 0.72  # the boxes behind the text
TEXT_RGB, DIM_RGB = (255.0, 255.0, 255.0), (190.0, 200.0, 215.0)  # dim: the set-up and names
ROWS = (("t", "t", "s"), ("pos err", "pos_err_mm", "mm"), ("ori err", "ori_err_deg", "deg"))  # name, log's
DIGITS = "0123456789.-> "  # what the numbers are made of (`number`)
CORNERS = ("right", "left")  # the text's box: at the top right (default) or the top left
FONTS = {"sans": "DejaVuSans.ttf", "bold": "DejaVuSans-Bold.ttf", "mono": "DejaVuSansMono.ttf"}


def error_colours(err_mm: NDArray[np.float64], scale: float = ERR_SCALE_MM) -> NDArray[np.float64]:
    """RGBA (n, 4): green at 0 mm, yellow at scale / 2, red at `scale` and above."""
    x = np.clip(np.asarray(err_mm, dtype=np.float64) / scale, 0.0, 1.0)
    red, green = np.clip(2.0 * x, 0.0, 1.0), np.clip(2.0 * (1.0 - x), 0.0, 1.0)
    return np.stack([red, green, np.zeros_like(x), np.ones_like(x)], axis=-1)


def check_error_scale(value: float | str) -> float | str:
    """`"auto"`, or the trail's error scale as a finite number of mm > 0; else InputError.

    Args:
        value: "auto" or the scale [mm]
    """
    hint = "give 'auto' (fitted to the run) or the error in mm (> 0) at which the trail turns red"
    if isinstance(value, str) and value == AUTO_SCALE:
        return AUTO_SCALE
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"{hint}; got {type(value).__name__} {value!r}", arg="error_scale")
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{hint}; got {float(value):g}", arg="error_scale")
    return float(value)


def auto_error_scale(err_mm: NDArray[np.float64]) -> float:
    """The scale "auto" means [mm]: the largest finite error rounded up to the next 1-2-5 step, at
    least AUTO_FLOOR_MM; an error on a step keeps it (2.0 -> 2, 2.01 -> 5, 0.03 -> 0.1).

    Args:
        err_mm: the run's position errors [mm]
    """
    err = np.asarray(err_mm, dtype=np.float64).ravel()
    err = err[np.isfinite(err)]
    peak = max(float(err.max()) if err.size else 0.0, AUTO_FLOOR_MM)
    decade = 10.0 ** math.floor(math.log10(peak))
    step = next(m * decade for m in (1.0, 2.0, 5.0, 10.0) if m * decade >= peak * (1 - 1e-9))
    return float(f"{step:.6g}")  # 0.30000000000000004 -> 0.3


def fit_scale(logs: Sequence[SimLog], value: float | str) -> float:
    """The scale [mm]: `value` checked (`check_error_scale`), "auto" fitted to the position errors of
    the runs `logs` (the worst of them: one scale for all the panes of a comparison)."""
    if (checked := check_error_scale(value)) != AUTO_SCALE:
        return float(checked)
    return auto_error_scale(np.concatenate([np.empty(0), *(log.pos_err_mm for log in logs)]))


def check_label(label: str | None) -> str | None:
    """`label` if it is None or one line of printable text, else InputError.

    Args:
        label: the label, or None
    """
    if label is not None and (not isinstance(label, str) or not label.isprintable()):
        raise InputError(f"must be one line of printable text or None, got {label!r}", arg="label")
    return label


def describe(summary: Mapping[str, Any]) -> list[str]:
    """The overlay's lines on the run's set-up: planner (/ criterion); controller; servo and rate
    (short lines: the box stays narrow, in its corner)."""
    s, rate = summary, summary.get("rate_hz")
    first = f"planner {s.get('planner') or '?'}" + (f" / {s['criterion']}" if s.get("criterion") else "")
    lines = [first] + ([f"ctrl {s['controller']}"] if s.get("controller") else [])
    last = [f"servo {s['servo']}"] if s.get("servo") else []
    last += [f"{rate:g} Hz"] if isinstance(rate, int | float) else []
    return lines + ([" \u00b7 ".join(last)] if last else [])


def font_px(height: int) -> int:
    """The overlay's text size [px] on frames `height` rows high (13 at 360 rows, 22 at 720)."""
    scale: float = (height / FONT_ROWS) ** FONT_POWER
    return max(MIN_FONT_PX, round(FONT_PX * scale))


def number(value: float) -> str:
    """A shown number: 3 decimals below 10, fewer above, ">99999" past that, "--" if NaN."""
    for limit, decimals in ((10, 3), (100, 2), (10_000, 1), (100_000, 0)):
        if abs(value) < limit:
            return f"{value:.{decimals}f}"
    return "--" if math.isnan(value) else ">99999"


class _Type:
    """Text in matplotlib's DejaVu fonts at `px` pixels (Agg): coverage 0..1, `height` rows high.
    One per size (`_types`), its masks kept: a second overlay of the size builds in ~12 ms, not ~50."""

    def __init__(self, px: int) -> None:
        import matplotlib
        from matplotlib.backends.backend_agg import RendererAgg
        from matplotlib.font_manager import FontProperties

        self.px, self.height, self.baseline = px, math.ceil(1.3 * px), round(1.02 * px)
        folder = Path(matplotlib.get_data_path(), "fonts", "ttf")
        self.props = {key: FontProperties(fname=str(folder / name), size=px) for key, name in FONTS.items()}
        self.agg: Any = cast(Any, RendererAgg)  # untyped; at 72 dpi a point is a pixel
        self.measure, self.masks = self.agg(8, 8, 72), cast(dict[tuple[str, str, int], Mask], {})
        self.advance = math.ceil(self.width("0" * 10, "mono") / 10)  # of a DejaVu Sans Mono glyph
        cells = {c: np.rint(self.mask(c, "mono", self.advance) * 256).astype(np.uint16) for c in DIGITS}
        self.atlas = {c: np.repeat(cell[..., None], 3, axis=2) for c, cell in cells.items()}  # 0..256

    def width(self, text: str, font: str = "sans") -> int:  # [px], the advance
        width: float = self.measure.get_text_width_height_descent(text, self.props[font], False)[0]
        return math.ceil(width)

    def mask(self, text: str, font: str = "sans", width: int = 0) -> Mask:
        """`text`'s coverage, `width` px wide or its own (+2); kept: not to be changed."""
        if (key := (text, font, width)) not in self.masks:
            canvas = self.agg(width or self.width(text, font) + 2, self.height, 72)
            (gc := canvas.new_gc()).set_foreground((1.0, 1.0, 1.0))
            canvas.draw_text(gc, 0 if width else 1, self.baseline, text, self.props[font], 0)
            self.masks[key] = (np.asarray(canvas.buffer_rgba())[..., 3] / 255).astype(np.float32)
        return self.masks[key]


_types = lru_cache(maxsize=8)(_Type)


class _Canvas:
    """A premultiplied RGBA layer (`colour` [0, 255] x alpha, `alpha` 0..1) built once."""

    def __init__(self, width: int, height: int) -> None:
        self.alpha = np.full((height, width), BOX_ALPHA, dtype=np.float32)
        self.colour = np.tile(np.multiply(BOX_RGB, BOX_ALPHA, dtype=np.float32), (height, width, 1))

    def paint(self, mask: NDArray[np.float32], x: int, y: int, rgb: Any) -> None:
        """Paint `rgb` through coverage `mask` at (x, y), over what is there (clipped to the layer)."""
        m = mask[: max(self.alpha.shape[0] - y, 0), : max(self.alpha.shape[1] - x, 0)]
        rows, cols = slice(y, y + m.shape[0]), slice(x, x + m.shape[1])
        colour = np.broadcast_to(np.asarray(rgb, np.float32), (*mask.shape, 3))[: m.shape[0], : m.shape[1]]
        self.colour[rows, cols] = colour * m[..., None] + self.colour[rows, cols] * (1 - m[..., None])
        self.alpha[rows, cols] = m + self.alpha[rows, cols] * (1 - m)


def _clip(x: int, y: int, w: int, h: int, limit: tuple[int, int]) -> tuple[int, int, int, int]:
    """The pixels (x0, y0, x1, y1) of a w x h box at (x, y) inside a frame of size `limit`."""
    x0, y0 = min(max(x, 0), limit[0]), min(max(y, 0), limit[1])
    return x0, y0, max(min(x + w, limit[0]), x0), max(min(y + h, limit[1]), y0)


class _Patch:
    """A layer placed at (x, y) of a frame of size `limit` (clipped to it), blended in uint16 (the
    arrays whole (rows, cols, 3), not broadcast over the colours: 5x faster)."""

    def __init__(self, canvas: _Canvas, x: int, y: int, limit: tuple[int, int]) -> None:
        self.box = x0, y0, x1, y1 = _clip(x, y, canvas.alpha.shape[1], canvas.alpha.shape[0], limit)
        self.rows, self.cols = slice(y0, y1), slice(x0, x1)
        sub = (slice(y0 - y, y1 - y), slice(x0 - x, x1 - x))
        a8 = np.rint(canvas.alpha[sub] * 256).astype(np.uint16)
        self.inv = np.repeat((256 - a8)[..., None], 3, axis=2)
        pre = np.rint(canvas.colour[sub] * 256).astype(np.uint16)
        self.pre = np.minimum(pre, 255 * a8[..., None])  # frame x inv + pre <= 255 x 256: no overflow
        self.work = np.empty_like(self.pre)

    def draw(self, frame: Frame, k: int) -> None:  # the same on every frame k
        np.multiply(frame[self.rows, self.cols], self.inv, out=self.work)
        np.add(self.work, self.pre, out=self.work)
        frame[self.rows, self.cols] = np.right_shift(self.work, 8, out=self.work)


class _Field:
    """A number per frame (`texts`, as long) in glyph cells from (x, y), white, clipped to `limit`."""

    def __init__(self, texts: list[str], atlas: dict[str, Any], x: int, y: int, limit: Any) -> None:
        self.texts, self.atlas = texts, atlas
        cell_h, cell_w, _ = atlas["0"].shape
        self.box = x0, y0, x1, y1 = _clip(x, y, len(texts[0]) * cell_w, cell_h, limit)
        self.rows, self.cols, self.size = slice(y0, y1), slice(x0, x1), (y1 - y0, x1 - x0)

    def draw(self, frame: Frame, k: int) -> None:
        if all(self.size):
            mask = np.hstack([self.atlas[c] for c in self.texts[k]])[: self.size[0], : self.size[1]]
            region = frame[self.rows, self.cols].astype(np.uint16)
            region += ((255 - region) * mask) >> 8
            frame[self.rows, self.cols] = region


class Overlay:
    """Text and a colour bar drawn over the frames of one run (or one pane of a comparison).

    Args:
        log: the run (its summary gives the set-up).
        steps: the logged step each frame shows (`Scene.steps`): frame k shows `log.t`,
            `log.pos_err_mm`, `log.ori_err_deg` at steps[k].
        width: the frame's (pane's) width [px].
        height: its height [px].
        err_scale: the trail's error scale [mm] (a `Scene`'s `err_scale`), or "auto".
        label: a first line in bold (for comparisons, "A: analytic").
        corner: where the text's box goes, "right" (the top right) or "left" (the top left: for the
            left one of two overlays side by side on one frame).

    `apply(frame, k)` draws on frame k in place. `boxes`: the pixels it changes, (x0, y0, x1, y1):
    the text's box at the top right, the colour bar's at the bottom left; `number_boxes`: those of
    the numbers that change per frame."""

    def __init__(
        self,
        log: SimLog,
        steps: Sequence[int] | NDArray[np.integer],
        width: int,
        height: int,
        err_scale: float | str = ERR_SCALE_MM,
        label: str | None = None,
        corner: str = "right",
    ) -> None:
        instance(log, SimLog, "log", "from kr5sim.simulate or kr5sim.run")
        if corner not in CORNERS:
            raise InputError(f"must be one of {', '.join(CORNERS)}, got {corner!r}", arg="corner")
        self.corner = corner
        self.steps = np.asarray(steps, dtype=np.int_).reshape(-1)
        if not len(self.steps) or self.steps.min() < 0 or self.steps.max() >= len(log.t):
            raise InputError(f"must be logged steps, 0 to {len(log.t) - 1} (Scene.steps)", arg="steps")
        (self.width, self.height), self.label = check_size((width, height)), check_label(label)
        self.shape = (self.height, self.width, 3)  # of the frames it draws on
        self.err_scale = fit_scale([log], err_scale)
        self.font_px = (font := _types(font_px(self.height))).px
        self.pad, self.margin = max(2, round(0.5 * font.px)), max(2, round(0.6 * font.px))
        info, self.fields = self._info(font, log)
        self.patches = [info, self._colour_bar(font)]
        self.boxes, self.number_boxes = [p.box for p in self.patches], [f.box for f in self.fields]
        self.parts: list[_Patch | _Field] = [*self.patches, *self.fields]

    @classmethod
    def for_scene(cls, scene: Any, width: int, height: int, label: str | None = None) -> Overlay:
        """The overlay of a `Scene`'s frames: its log, steps and error scale.

        Args:
            scene: the `Scene`
            width: the frame's width [px]
            height: its height [px]
            label: a first line in bold, or None
        """
        return cls(scene.log, scene.steps, width, height, scene.err_scale, label)

    def apply(self, frame: Frame, k: int) -> Frame:
        """Draw the overlay of frame k on `frame` ((height, width, 3) uint8, changed in place); returns it.

        Args:
            frame: the frame (height, width, 3), uint8
            k: the frame's index
        """
        if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 or frame.shape != self.shape:
            got = getattr(frame, "shape", type(frame).__name__)
            raise InputError(f"must be a uint8 array of shape {self.shape}, got {got}", arg="frame")
        if not 0 <= k < len(self.steps):
            raise InputError(f"must be a frame number, 0 to {len(self.steps) - 1}, got {k}", arg="k")
        for part in self.parts:
            part.draw(frame, k)
        return frame

    def _info(self, font: _Type, log: SimLog) -> tuple[_Patch, list[_Field]]:
        """The top-right (or top-left) box: label, set-up, and the time and errors of each frame."""
        pad, line = self.pad, font.height
        lines = [(self.label, "bold", TEXT_RGB)] if self.label else []
        lines += [(text, "sans", DIM_RGB) for text in describe(log.summary)]
        rows = [(name, [number(v) for v in getattr(log, key)[self.steps]], unit) for name, key, unit in ROWS]
        chars = max(len(text) for _, texts, _ in rows for text in texts)
        number_x = pad + max(font.width(name) for name, _, _ in rows) + round(0.6 * font.px)
        unit_x = number_x + chars * font.advance + round(0.3 * font.px)
        inner = [font.width(text, kind) for text, kind, _ in lines]
        inner.append(unit_x - pad + max(font.width(unit) for _, _, unit in rows))
        width = max(1, min(max(inner) + 2 * pad, self.width - 2 * self.margin))
        canvas = _Canvas(width, 2 * pad + line * (len(lines) + len(rows)))
        for i, (text, kind, rgb) in enumerate(lines):
            canvas.paint(font.mask(text, kind), pad - 1, pad + i * line, rgb)
        x = max(self.width - self.margin - width, 0) if self.corner == "right" else self.margin
        limit = (min(x + width, self.width), min(self.margin + canvas.alpha.shape[0], self.height))
        fields = []
        for i, (name, texts, unit) in enumerate(rows):
            y = pad + (len(lines) + i) * line
            canvas.paint(font.mask(name), pad - 1, y, DIM_RGB)
            canvas.paint(font.mask(unit), unit_x - 1, y, TEXT_RGB)
            origin = (x + number_x, self.margin + y)
            fields.append(_Field([t.rjust(chars) for t in texts], font.atlas, *origin, limit))
        return _Patch(canvas, x, self.margin, (self.width, self.height)), fields

    def _colour_bar(self, font: _Type) -> _Patch:
        """The bottom-left box: the trail's colours from 0 to the scale [mm], ticks at 0, half, all."""
        pad, px, scale = self.pad, font.px, self.err_scale
        title = "trail error [mm]"
        bar_w, bar_h = max(font.width(title), 8 * px), max(3, round(0.7 * px))
        tick_w, tick_h = max(1, round(px / 12)), max(2, round(0.3 * px))
        bar_y = pad + font.height
        labels_y = bar_y + bar_h + tick_h - round(0.1 * px)
        canvas = _Canvas(bar_w + 2 * pad, labels_y + font.height + pad // 2)
        canvas.paint(font.mask(title), pad - 1, pad, DIM_RGB)
        rgb = error_colours(np.linspace(0.0, scale, bar_w), scale)[None, :, :3] * 255
        canvas.paint(np.ones((bar_h, bar_w), np.float32), pad, bar_y, rgb)
        for value in (0.0, scale / 2, scale):
            x = pad + round(value / scale * (bar_w - 1))
            tick_x = min(max(x - tick_w // 2, pad), pad + bar_w - tick_w)
            canvas.paint(np.ones((tick_h, tick_w), np.float32), tick_x, bar_y + bar_h, TEXT_RGB)
            w = font.width(text := f"{value:g}")
            canvas.paint(font.mask(text), min(max(x - w // 2, pad), pad + bar_w - w) - 1, labels_y, TEXT_RGB)
        y = self.height - self.margin - canvas.alpha.shape[0]
        return _Patch(canvas, self.margin, y, (self.width, self.height))
