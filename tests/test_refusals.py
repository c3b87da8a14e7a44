"""Failures are failures and messages tell the truth: a planner far off its path fails, bad inputs
are refused before anything runs with a message naming the input, its value and what to do, and
the control clock is exact."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kr5sim import KR5, InputError, PlanningError, load_path, make_pose, plan, run, sample
from kr5sim.app.cli import main
from kr5sim.planning import CartesianPath, Line, circle

FAR = make_pose([1.3, 0.0, 0.9], np.diag([-1.0, 1.0, -1.0]))  # the tool pointing down, 1.3 m out


def far_line() -> CartesianPath:
    """A line from 1.3 m to 1.6 m out: it leaves the reachable shell (about 1.33 m from the shoulder)."""
    end = FAR.copy()
    end[0, 3] = 1.6
    return CartesianPath((Line(FAR, end),), np.array([0.25]))


@pytest.mark.parametrize("planner", ["jacobian", "pinv", "clik"])
def test_a_planner_off_its_path_fails_unless_allowed(planner: str) -> None:
    """Beyond reach the Jacobian planners' own error grows past 100 mm: a PlanningError naming the
    sample; with max_error_mm=None the plan is kept and reports its error."""
    samples = sample(far_line(), steps=100)
    with pytest.raises(PlanningError, match=r"own error is [0-9.]+ mm here .* limit 100 mm") as err:
        plan(KR5(), samples, planner)
    assert 0 < err.value.index <= 100
    kept = plan(KR5(), samples, planner, max_error_mm=None)
    assert kept.pos_error.max() > 0.1


def test_the_error_limit_is_in_millimetres() -> None:
    """A limit just above the plan's own error keeps it, one just below fails (the limit is in mm)."""
    samples = sample(load_path("circle"), steps=100)
    worst_mm = plan(KR5(), samples, "jacobian").pos_error.max() * 1e3  # about 19 mm, open loop
    plan(KR5(), samples, "jacobian", max_error_mm=worst_mm * 1.0002)
    with pytest.raises(PlanningError):
        plan(KR5(), samples, "jacobian", max_error_mm=worst_mm * 0.9998)


def test_plan_cli_exits_2_off_the_path_and_0_with_allow_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`kr5sim plan` exits 2 on a Jacobian plan far off its path, saying which flags keep it."""
    task = tmp_path / "far.toml"
    task.write_text(
        'start = [1.3, 0, 0.9, 0, 180, 0]\n[[moves]]\ntype = "line"\nto = [1.6, 0, 0.9, 0, 180, 0]\n'
    )
    assert main(["plan", "--path", str(task), "--planner", "jacobian"]) == 2
    assert "--max-error MM (or pass --allow-error)" in capsys.readouterr().err
    assert main(["plan", "--path", str(task), "--planner", "jacobian", "--allow-error"]) == 0


def test_a_start_outside_the_limits_is_named() -> None:
    """q_start with A1 at 1000 deg is refused as such, not as an unreachable path sample."""
    q = np.radians([1000.0, 90, 0, 0, 0, 0])
    with pytest.raises(
        InputError, match=r"theta1 \(DH\) is at 1000.00 deg, outside its range -155 .. 155"
    ) as err:
        plan(KR5(), sample(load_path("line"), steps=10), "analytic", q_start=q)
    assert err.value.arg == "q_start"


def test_a_pose_that_is_not_a_rotation_is_refused() -> None:
    """A reflection or a skewed matrix is refused by ik and solutions with its deviation."""
    robot = KR5()
    pose = robot.fk(robot.home)
    mirrored = pose.copy()
    mirrored[:3, 0] *= -1.0
    with pytest.raises(InputError, match="reflection"):
        robot.ik(mirrored)
    skewed = pose.copy()
    skewed[:3, :3] *= 1.01
    with pytest.raises(InputError, match=r"not a rotation: \|R\^T R - I\| reaches 0.0201"):
        robot.solutions(skewed)


def test_every_sampling_has_its_start_and_end() -> None:
    """However slow the clock, a path sampled at a rate starts at t = 0 and ends at its end."""
    path = load_path("line")
    samples = sample(path, rate=1e-10)
    assert samples.t.tolist() == [0.0, path.duration]
    assert np.allclose(samples.pose[0], path.segments[0].start)


def test_the_run_of_a_tiny_path_is_a_run() -> None:
    """A path that takes less than one tick simulates with the default servo (no IndexError): joint
    interpolation from its start to its end, however far that strays from the line."""
    with pytest.warns(Warning, match="outside the paper's"):
        log = run(rate=1e-3, settle=0.1, max_error_mm=None, speed_tolerance=None)
    assert log.summary["stopped"] is None and log.tick.max() == 1


def test_a_12_ms_cycle_typed_as_a_number_tracks_like_the_exact_one() -> None:
    """83.333333 Hz (the KRC's 12 ms typed as a number) puts its ticks on the same physics steps as
    1/0.012 Hz: the tracking error agrees within 10 %, on the paper's line and on a small circle."""
    start = make_pose([0.85, 0.0, 0.9], np.diag([-1.0, 1.0, -1.0]))
    small = circle((0.8, 0.0, 0.9), 0.05, (0.0, 0.0, 1.0), start, 0.25, accel=1.0, name="small")
    for path in ("line", small):
        with pytest.warns(Warning, match="outside the paper's"):
            exact = run(path, rate=1 / 0.012).summary["pos_err_max_mm"]
        with pytest.warns(Warning, match="outside the paper's"):
            typed = run(path, rate=83.333333).summary["pos_err_max_mm"]
        assert abs(typed - exact) <= 0.1 * exact


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "--duration", "1e9"], "makes 25,000,000,001 samples, more than 1,000,000"),
        (["run", "--settle", "1e6"], "physics steps"),
        (["info", "--tool", "1e308"], "--tool: the tool offset b6 must be 0 to 2 m"),
        (["run", "--log", "/dev/null"], "--log /dev/null: exists and is not a regular file"),
        (["plan", "--out", ""], "--out : give a file name ending in .csv, .json, .npz"),
        (["paper", "--out", ""], "--out: give a folder name"),
        (["run", "--fps", "0.001", "--still", "s.png"], "--fps: must be 1 to 240 frames per second"),
        (["run", "--video", "v.mp4/x.mp4"], "is not a folder"),
        (["run", "--q-start", "1000", "0", "0", "0", "0", "0"], "--q-start: theta1 (DH) is at 1000.00 deg"),
    ],
)
def test_bad_options_are_refused_before_anything_runs(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    """Each bad option exits 2 with one line naming the flag, the value and what is wrong, and
    writes nothing."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "v.mp4").write_bytes(b"a file, not a folder")
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_a_missing_offscreen_library_is_found_before_simulating(tmp_path: Path) -> None:
    """MUJOCO_GL naming a backend whose library is not installed fails before the run, saying what to
    install (run in a process that sees no such library)."""
    code = (
        "import ctypes.util, sys; ctypes.util.find_library = lambda name: None; "
        "from kr5sim.app.cli import main; sys.exit(main(['run', '--still', 's.png']))"
    )
    env = {**os.environ, "MUJOCO_GL": "osmesa"}
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 2
    assert "needs libOSMesa, which is not installed" in done.stderr and "simulat" not in done.stdout
    assert list(tmp_path.iterdir()) == []


def test_a_speed_and_a_duration_together_are_refused() -> None:
    """`run(speed=..., duration=...)` says to choose one instead of silently taking the duration."""
    with pytest.raises(InputError, match="not both"):
        run("line", speed=0.1, duration=2.0)


def test_an_error_a_stop_caused_is_the_stop(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A signal that lands inside an import makes it fail (`ImportError: initialization failed`):
    with the stop requested, that is exit 130 and "interrupted", not a traceback; without, it is raised."""
    from kr5sim.app.cli import commands
    from kr5sim.files import request_stop

    def broken(args: object) -> str:
        request_stop()
        raise ImportError("initialization failed")

    monkeypatch.setitem(commands.COMMANDS, "info", broken)
    assert main(["info"]) == 130
    assert capsys.readouterr().err.strip() == "kr5sim info: interrupted"

    def bug(args: object) -> str:
        raise ImportError("a real bug")

    monkeypatch.setitem(commands.COMMANDS, "info", bug)
    with pytest.raises(ImportError, match="a real bug"):
        main(["info"])
