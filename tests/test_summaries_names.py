"""File names built from user data (task names, controllers, node ids) are safe basenames: a plot
named after a hostile task name lands inside its folder and nowhere else."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kr5sim
from kr5sim.errors import InputError
from kr5sim.files import SAFE_NAME_LENGTH, inside
from kr5sim.testing import TrackingFailure, assert_tracks, safe_name
from kr5sim.testing.checks import plot_name

SAFE = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")
HOSTILE = [
    "../../escape",
    "..",
    ".",
    "/etc/passwd",
    "/tmp/abs/plot",
    "a\x00b",
    "\udcff\udcfe odd bytes",
    "C:\\Windows\\x",
    "~/home",
    ".hidden",
    "tab\tnew\nline",
    "é und ß",
    "x" * 5000,
    "",
]


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.text(max_size=300))
def test_safe_name_is_always_a_bounded_basename(text: str) -> None:
    """Any text, surrogates and NUL included, gives a non-empty name of safe characters, without a
    leading dot, at most SAFE_NAME_LENGTH long."""
    name = safe_name(text)
    assert SAFE.fullmatch(name) and len(name) <= SAFE_NAME_LENGTH and name not in (".", "..")


@pytest.mark.parametrize("text", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_names_become_plain_names(text: str) -> None:
    """Separators, NUL, odd bytes, drive letters and leading dots never survive into the name."""
    name = safe_name(text)
    assert SAFE.fullmatch(name) and "/" not in name and "\\" not in name and not name.startswith(".")
    assert Path(name).name == name


def test_safe_name_keeps_plain_names_and_long_names_apart() -> None:
    """A plain name is kept as it is; names that differ only where characters were replaced, or only
    at their end past the length, stay different."""
    assert safe_name("tracking_line_analytic") == "tracking_line_analytic"
    assert safe_name("random line 0 (seed 3)").startswith("random_line_0_seed_3_")
    assert safe_name("a b") != safe_name("a/b") != safe_name("a_b") == "a_b"
    a, b = safe_name("y" * 300 + "a"), safe_name("y" * 300 + "b")
    assert a != b and len(a) == len(b) == SAFE_NAME_LENGTH


def test_inside_refuses_a_name_that_leaves_the_folder(tmp_path: Path) -> None:
    """The final check: a name that is not a plain basename is refused, a safe one accepted."""
    with pytest.raises(InputError, match="leaves the folder"):
        inside(tmp_path, "../x.png", "plot_dir")
    with pytest.raises(InputError, match="leaves the folder"):
        inside(tmp_path, "/tmp/x.png", "plot_dir")
    assert inside(tmp_path, "x.png", "plot_dir") == tmp_path / "x.png"


@pytest.fixture(scope="module")
def line_log() -> kr5sim.SimLog:
    """The paper's line at 10 Hz: 1.3 mm at its worst, so a limit of 0.01 mm fails."""
    return kr5sim.run("line", rate=10)


@pytest.mark.parametrize(
    "name", ["../../escape", "/tmp/kr5_abs_escape", "a\x00b/../../c", "z" * 400, "a$x^$b"]
)
def test_a_hostile_task_name_plots_inside_plot_dir(
    tmp_path: Path, line_log: kr5sim.SimLog, name: str
) -> None:
    """assert_tracks' plot for a task named to escape (../, an absolute path, NUL, 400 characters, a
    title matplotlib would read as maths), or driven by a controller whose name is a file path, is one
    PNG directly in plot_dir; nothing else is created anywhere under tmp_path."""
    folder = tmp_path / "a" / "plots"
    for controller in ("precomputed", "../../examples/dls_controller.py:DampedLeastSquares"):
        summary = {**line_log.summary, "path": name, "controller": controller}
        log = dataclasses.replace(line_log, summary=summary)
        with pytest.raises(TrackingFailure) as failure:
            assert_tracks(log, max_mm=0.01, plot_dir=folder)
        plot = failure.value.plot
        assert plot is not None and plot.parent == folder and plot.name == plot_name(summary)
        assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"plot: {plot}" in str(failure.value)
    made = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
    assert made[:2] == ["a", "a/plots"] and all(m.startswith("a/plots/") for m in made[2:]) and len(made) == 4


def test_a_hostile_task_name_is_one_plain_line_in_the_summaries(tmp_path: Path) -> None:
    """A task name with a line break, a terminal escape, NUL and a right-to-left override prints as
    escapes on the summary's one line, in `plan` and `run` alike."""
    from kr5sim.app.text import shown

    name = "a\nb\x1b[31m\x00\u202eevil é"
    assert shown(name) == "a\\nb\\x1b[31m\\x00\\u202eevil é"
    task = tmp_path / "t.toml"
    task.write_text(
        f"name = {json.dumps(name)}\nstart = [0.9, 0, 1.0, 0, 90, 0]\nspeed = 0.1\n"
        '[[moves]]\ntype = "line"\nto = [0.9, 0.1, 1.0, 0, 90, 0]\n',
        encoding="utf-8",
    )
    log = kr5sim.run(str(task), rate=10)
    from kr5sim.app.text import run_text

    first = run_text(log.summary).splitlines()[0]
    assert "a\\nb\\x1b[31m" in first and "\x1b" not in first


def test_a_speed_the_ramps_cannot_reach_is_said_as_reached() -> None:
    """`run --speed 100` on the line (1 m/s^2 ramps): the summary keeps the asked speed and gives the
    profile's peak, sqrt(length x accel); the text says the peak and what was asked."""
    from kr5sim.app.text import run_text

    log = kr5sim.run("line", speed=100.0, rate=10)
    s = log.summary
    assert s["speed_m_s"] == 100.0
    assert s["speed_peak_m_s"] == pytest.approx(np.sqrt(log.path.length * 1.0), rel=1e-12)
    assert "line at 0.908 m/s, the most its ramps reach of the 100 asked" in run_text(s).splitlines()[0]
    plain = kr5sim.run("line", rate=10).summary
    assert plain["speed_peak_m_s"] == plain["speed_m_s"] == 0.25
    assert "line at 0.25 m/s (" in run_text(plain)
