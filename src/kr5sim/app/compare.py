"""Comparisons: two or more configurations of one task run one after the other (`compare`), and shown
together (`write_comparison`): one video with the arms side by side or overlaid, one plot with every
error curve, one table (Markdown and JSON) and an HTML page holding all three.

A configuration is a few of `kr5sim run`'s options, `KEY=VALUE` pairs joined by commas on the command
line (`CONFIG_KEYS`: a sweep's axes, `believed_payload` and a `label`), on top of the options all of
them share (the path, its speed, the tool, the payload ...). The files are `kr5sim.app.compare_report`'s.
"""

from __future__ import annotations

import hashlib
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kr5sim.app.sweep.spec import AXES
from kr5sim.app.text import PACE_TOLERANCE, format_table
from kr5sim.errors import InputError, Kr5simError, Kr5simWarning, SimulationError
from kr5sim.experiment import RunConfig, compare_keys, config_options, run
from kr5sim.sim import SimLog
from kr5sim.viz import check_label

CONFIG_KEYS = compare_keys()  # a sweep's axes, believed_payload and a label
NUMBERS = tuple(k for k in CONFIG_KEYS if k in AXES and config_options()[k][1].number)  # text is a number
MAX_CONFIGS = 4  # a video pane each (2x2 at most)
FOLDER_CHARS = re.compile(r"[^A-Za-z0-9_=.-]+")  # what a folder name from the configurations may not hold
LOSSY_CHARS = re.compile(
    r"[^A-Za-z0-9_=.,-]|\.\."
)  # a text with these may share its folder name with another
MAX_FOLDER = 80  # characters of such a name (a longer one is cut and ends in a digest of the whole)
HEADER = (
    "config",
    "planner",
    "controller",
    "servo",
    "rate [Hz]",
    "max [mm]",
    "rms [mm]",
    "max [deg]",
    "final [mm]",
    "speed / limit",
    "torque / limit",
    "stopped",
)


@dataclass(frozen=True)
class Config:
    """One configuration: its `label` and its `RunConfig` fields (`options`)."""

    label: str
    options: dict[str, Any]
    named: bool = False  # the label was given (label=...), not made from the values


@dataclass(frozen=True)
class Comparison:
    """The runs of a comparison, in the order given: `configs[i]` gave `logs[i]`.

    Attributes:
        path: the task's name.
        configs: the configurations, each its label and its `RunConfig` fields.
        logs: their runs' `SimLog`s (a run that stopped early: its log until then).
        shared: the options under every configuration (those `shared` set apart from the defaults).
    """

    path: str
    configs: tuple[Config, ...]
    logs: tuple[SimLog, ...]
    shared: Mapping[str, Any] = field(default_factory=dict)  # the options under every configuration

    @property
    def labels(self) -> list[str]:
        """The configurations' labels, in order."""
        return [c.label for c in self.configs]


def parse_config(text: str) -> dict[str, Any]:
    """`planner=jacobian,rate=10,label=eq. 14` -> {"planner": "jacobian", "rate": 10.0, "label": ...}."""
    if not isinstance(text, str) or not text.strip():
        raise InputError(
            "give KEY=VALUE pairs joined by commas, e.g. planner=jacobian,rate=10",
            arg="config",
            value=repr(text),
        )
    out: dict[str, Any] = {}
    for part in text.split(","):
        key, sep, value = (s.strip() for s in part.partition("="))
        if not sep or not key or not value:
            raise InputError(
                f"{part.strip()!r} is not KEY=VALUE (keys: {', '.join(CONFIG_KEYS)})",
                arg="config",
                value=text,
            )
        if key in out:
            raise InputError(f"{key} is given twice", arg="config", value=text)
        out[key] = _number(key, value, text) if key in NUMBERS and value != "none" else value
    return out


def _number(key: str, value: str, text: str) -> float:
    try:
        return float(value)
    except ValueError:
        raise InputError(f"{key} must be a number, got {value!r}", arg="config", value=text) from None


def check_configs(configs: Sequence[Mapping[str, Any] | str]) -> tuple[Config, ...]:
    """Two to `MAX_CONFIGS` configurations (mappings or `parse_config` text), checked like a sweep's
    axes; a configuration without a label is named by what sets it apart, labels are unique."""
    if isinstance(configs, str | Mapping) or not 2 <= len(configs) <= MAX_CONFIGS:
        raise InputError(
            f"compare 2 to {MAX_CONFIGS} configurations, e.g. planner=analytic and planner=jacobian",
            arg="config",
        )
    here = Path.cwd() / "compare"  # a tool or plant file is read relative to the working folder
    out = []
    for i, config in enumerate(configs):
        given = dict(parse_config(config) if isinstance(config, str) else config)
        label = given.pop("label", None)
        believed = given.pop("believed_payload", None)
        try:
            checked = {key: _axis(key, value, here) for key, value in given.items()}
        except InputError as exc:
            raise InputError(f"configuration {i + 1}: {exc.message}", arg="config") from None
        options = dict(checked)
        if believed is not None:
            options["believed_payload"] = _believed(believed, i)
        try:
            named = check_label(label) is not None
            label = label or _label(given, believed) or f"config {i + 1}"
        except InputError as exc:
            raise InputError(f"configuration {i + 1}: the label {exc.message}", arg="config") from None
        out.append(Config(label, options, named))
    labels = [c.label for c in out]
    if len(set(labels)) < len(labels):
        raise InputError(
            f"two configurations are both labelled {_repeated(labels)!r}: give each its own label=NAME",
            arg="config",
        )
    return tuple(out)


def _axis(key: str, value: Any, here: Path) -> Any:
    if key not in AXES:
        raise InputError(f"unknown key {key!r} (keys: {', '.join(CONFIG_KEYS)})")
    return AXES[key](value, here)


def _believed(value: Any, i: int) -> Any:
    """believed_payload: "known" (the real load: the default), "none" or a mass [kg]."""
    if value == "known":
        return "known"
    if value == "none":
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(
            f"configuration {i + 1}: believed_payload must be known, none or a mass [kg], got {value!r}",
            arg="config",
        ) from None


def _label(given: Mapping[str, Any], believed: Any) -> str:
    units = {"rate": "Hz", "speed": "m/s", "accel": "m/s^2", "payload": "kg payload"}
    parts = [f"{v:g} {units[k]}" if isinstance(v, float) else str(v) for k, v in given.items()]
    if believed is not None:
        words = {"none": "unknown", "known": "known"}
        parts.append(words.get(str(believed), f"believed {believed} kg"))
    return " ".join(parts)


def _repeated(labels: list[str]) -> str:
    return next(label for label in labels if labels.count(label) > 1)


def compare(
    configs: Sequence[Mapping[str, Any] | str],
    shared: RunConfig | str = "line",
    progress: Any = None,
    **fields: Any,
) -> Comparison:
    """Run each configuration (`check_configs`) on top of `shared` (a `RunConfig`, or a path and
    `RunConfig` `fields`); a run that fails raises its error, naming the configuration.

    Args:
        configs: 2 to `MAX_CONFIGS` configurations: mappings of `RunConfig` fields (and `label`), or
            text such as "planner=jacobian,rate=10,label=eq. 14"
        shared: what every configuration runs on: a `RunConfig`, or a path ("line", "circle", a
            task file)
        progress: called with the fraction done of all the runs (0 to 1), or None
        **fields: `RunConfig` fields every configuration shares, on top of `shared`

    Raises:
        InputError: fewer than 2 or more than `MAX_CONFIGS` configurations, or an option not valid.
        Kr5simError: a run that fails before it is simulated, naming its configuration.
    """
    checked = check_configs(configs)
    base = shared.replace(**fields) if isinstance(shared, RunConfig) else RunConfig(path=shared, **fields)
    logs = []
    for i, config in enumerate(checked):
        part = None if progress is None else _part(progress, i, len(checked))
        try:
            logs.append(run(_config(base, config, i), progress=part))
        except SimulationError as exc:  # stopped: shown up to there, like the others
            if exc.log is None:
                raise _named(exc, i, config) from None
            logs.append(exc.log)
            warnings.warn(
                f"configuration {i + 1} ({config.label}) stopped: {exc}", Kr5simWarning, stacklevel=2
            )
        except Kr5simError as exc:
            raise _named(exc, i, config) from None
    used = tuple(_speed_used(i, c, log) for i, (c, log) in enumerate(zip(checked, logs, strict=True)))
    path = base.path if isinstance(base.path, str) else base.path.name
    return Comparison(str(path), used, tuple(logs), _given(base))


def _config(base: RunConfig, config: Config, i: int) -> RunConfig:
    """`base` with the configuration's options on top."""
    return base.replace(**config.options)


def _given(base: RunConfig) -> dict[str, Any]:
    """The options `base` sets apart from the defaults (its path aside): those every configuration shares."""
    default = RunConfig().summary()
    return {k: v for k, v in base.summary().items() if k != "path" and v != default[k]}


def peak_speed(log: SimLog) -> float | None:
    """The fastest the run's desired TCP moves along its lines and circles [m/s] (the summary's
    `speed_peak_m_s`: PTP moves, timed by their axes, left out), None if it has none."""
    peak = log.summary.get("speed_peak_m_s")
    return None if peak is None else float(peak)


def _speed_used(i: int, config: Config, log: SimLog) -> Config:
    """`config`, its made label showing the speed its run used when that is not the one it asked for
    (a short segment's ramps or `timing="feasible"` keep it lower), with a warning saying so."""
    asked = config.options.get("speed")
    used = peak_speed(log)
    if not isinstance(asked, float) or used is None or abs(used - asked) <= PACE_TOLERANCE * asked:
        return config
    warnings.warn(
        f"configuration {i + 1} ({config.label}) asked for {asked:g} m/s; its lines and circles"
        f" peak at {used:.3g} m/s (ramps too short to reach it, or re-timed): it is labelled by"
        " the speed it ran",
        Kr5simWarning,
        stacklevel=3,
    )
    if config.named:
        return config
    label = config.label.replace(f"{asked:g} m/s", f"{used:.3g} m/s (asked {asked:g})", 1)
    return Config(label, config.options, config.named)


def folder_name(configs: Sequence[str], path: str | Path = "line") -> str:
    """A folder name for a comparison of `configs` (their command-line text) on `path`: the path's
    name, then the configurations joined by "_vs_" (`circle_planner=analytic_vs_planner=jacobian-rate=10`),
    in letters, digits and - _ = . only (a run of anything else becomes "-"), with no "..", at most
    `MAX_FOLDER` characters (a longer name is cut and ends in 8 hex digits of the whole, and so does a
    name from texts with other characters than those and ",": "label=日本" and "label=中国" differ)."""

    def safe(text: str) -> str:
        return re.sub(r"\.{2,}", ".", FOLDER_CHARS.sub("-", text.strip())).strip("-.")

    texts = [Path(str(path)).stem, *(str(c) for c in configs)]
    compared = "_vs_".join(part for part in map(safe, texts[1:]) if part)
    name = "_".join(part for part in (safe(texts[0]), compared) if part) or "compare"
    digest = hashlib.sha256("\0".join(texts).encode("utf-8", "surrogatepass")).hexdigest()[:8]
    if len(name) > MAX_FOLDER:
        name = f"{name[: MAX_FOLDER - 9].rstrip('-.')}-{digest}"
    elif any(LOSSY_CHARS.search(text) for text in texts):  # two texts could give one name: tell them apart
        name = f"{name[: MAX_FOLDER - 9]}-{digest}"
    return name


def _named(exc: Kr5simError, i: int, config: Config) -> Kr5simError:
    """`exc` with its message after the configuration's number and label (an InputError about one
    of run's arguments becomes one about the configuration)."""
    where = f"configuration {i + 1} ({config.label})"
    if isinstance(exc, InputError):
        return InputError(f"{where}: {exc.arg + ': ' if exc.arg else ''}{exc.message}", arg="config")
    exc.args = (f"{where}: {exc}",)
    return exc


def _part(progress: Any, i: int, count: int) -> Any:
    """`progress` told run i's fraction as part of `count` runs'."""
    return lambda fraction: progress((i + fraction) / count)


def table_rows(comparison: Comparison) -> list[dict[str, Any]]:
    """One row per run: the configuration and its headline numbers (SI-ish units in the key names)."""
    rows = []
    for config, log in zip(comparison.configs, comparison.logs, strict=True):
        s = log.summary
        stopped = s.get("stopped")
        rows.append(
            {
                "label": config.label,
                "planner": s["planner"],
                "controller": s["controller"],
                "servo": s["servo"],
                "rate_hz": s["rate_hz"],
                "pos_err_max_mm": s["pos_err_max_mm"],
                "pos_err_rms_mm": s["pos_err_rms_mm"],
                "ori_err_max_deg": s["ori_err_max_deg"],
                "pos_err_final_mm": s["pos_err_final_mm"],
                "joint_speed_peak_ratio": s["joint_speed_peak_ratio"],
                "torque_peak_ratio": s["torque_peak_ratio"],
                "stopped": stopped,
            }
        )
    return rows


def table_cells(comparison: Comparison) -> list[list[str]]:
    """The table's rows as text, one per run (the columns of `HEADER`)."""
    cells = []
    for r in table_rows(comparison):
        numbers = [r["pos_err_max_mm"], r["pos_err_rms_mm"], r["ori_err_max_deg"], r["pos_err_final_mm"]]
        cells.append(
            [
                r["label"],
                r["planner"],
                r["controller"],
                r["servo"],
                f"{r['rate_hz']:g}",
                *(f"{v:.3f}" for v in numbers),
                f"{r['joint_speed_peak_ratio']:.2f}",
                f"{r['torque_peak_ratio']:.2f}",
                _why(r["stopped"]),
            ]
        )
    return cells


def _why(stopped: Any) -> str:
    """A stopped run's reason in a word or two ("diverged", "infeasible"; the rest in the JSON)."""
    return "-" if not stopped else str(stopped).split(":")[0]


def table_text(comparison: Comparison) -> str:
    """The table as aligned text."""
    return format_table(list(HEADER), table_cells(comparison))
