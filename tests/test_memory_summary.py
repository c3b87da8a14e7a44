"""The run's streamed summary against whole-array computations, its joint margins at every step and
the Jacobian's smallest singular value at the ticks and between them, the controller named in the
monitor's messages, and the kept rows in an unnamed temporary file (the log's arrays map it)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from kr5sim import KR5, SimulationError, run, simulate
from kr5sim.errors import InputError
from kr5sim.planning import line, paper_line, plan, sample
from kr5sim.planning.diagnostics import SIGMA_REFINE
from kr5sim.sim import SimLog, log, monitor, runner
from kr5sim.sim.log import RowFile, first_of_tick
from kr5sim.sim.recorder import joint_margins, sigma_min


def whole_array_summary(simlog: SimLog, robot: KR5) -> dict[str, Any]:
    """The summary's streamed numbers computed at once from a log of every physics step: the margins
    over every step, sigma_min over every step where that is below `SIGMA_REFINE` (else at the ticks)."""
    at_tick = first_of_tick(simlog.tick)
    t, q = simlog.t, simlog.q
    margin, sigma = joint_margins(robot, q), sigma_min(robot, q)
    if sigma.min() >= SIGMA_REFINE:
        sigma, sigma_t = sigma[at_tick], t[at_tick]
    else:
        sigma_t = t
    return {
        "pos_err_max_mm": simlog.pos_err_mm.max(),
        "pos_err_rms_mm": np.sqrt(np.mean(simlog.pos_err_mm**2)),
        "pos_err_final_mm": simlog.pos_err_mm[-1],
        "ori_err_max_deg": simlog.ori_err_deg.max(),
        "ori_err_rms_deg": np.sqrt(np.mean(simlog.ori_err_deg**2)),
        "ori_err_final_deg": simlog.ori_err_deg[-1],
        "joint_speed_peak_deg_s": np.degrees(np.abs(simlog.qdot).max(axis=0)),
        "torque_peak_nm": np.abs(simlog.force).max(axis=0),
        "joint_margin_deg": np.degrees(margin.min(axis=0)),
        "joint_margin_t_s": t[margin.argmin(axis=0)],
        "joint_margin_lower": (q - robot.joint_limits[:, 0] <= robot.joint_limits[:, 1] - q)[
            margin.argmin(axis=0), np.arange(6)
        ],
        "sigma_min": sigma.min(),
        "sigma_min_t_s": sigma_t[sigma.argmin()],
    }


@pytest.mark.parametrize(
    ("path", "options"),
    [
        ("line", {"rate": 25}),
        ("circle", {"rate": 10, "interp": "hold", "servo": "pd"}),
        ("line", {"rate": 50, "tool": 0.1, "settle": 3.0}),  # three chunks, another TCP
    ],
)
def test_streamed_summary_equals_the_whole_array_computation(path: str, options: dict[str, Any]) -> None:
    """Errors, peaks, joint margins and sigma_min, folded chunk by chunk, equal the whole log's."""
    simlog = run(path, **options)
    robot = KR5(options.get("tool", 0.0))
    summary: dict[str, Any] = dict(simlog.summary)
    expected = whole_array_summary(simlog, robot)
    sides = expected.pop("joint_margin_lower")
    for key, value in expected.items():
        np.testing.assert_allclose(summary[key], value, rtol=1e-12, atol=1e-12, err_msg=key)
    assert summary["joint_margin_side"] == ["lower" if lower else "upper" for lower in sides]
    assert len(summary["joint_margin_deg"]) == len(summary["joint_margin_t_s"]) == 6


def test_a_start_at_a_limit_and_a_singularity_is_found_at_t_0() -> None:
    """A plan held at A1's upper limit with the wrist straight (A5 = 0): A1's margin is 0 and sigma_min
    is J's at that pose (about 0), both first reached at t = 0."""
    robot = KR5()
    planned = plan(robot, sample(paper_line(), rate=25), "analytic")
    q_held = planned.q[0].copy()
    q_held[0], q_held[4] = robot.joint_limits[0, 1], 0.0
    held = dataclasses.replace(planned, q=np.tile(q_held, (len(planned.q), 1)))
    summary = simulate(held, settle=0.0, max_error_mm=math.inf).summary
    assert summary["joint_margin_deg"][0] == pytest.approx(0.0, abs=1e-3)
    assert summary["joint_margin_t_s"][0] == 0.0 and summary["joint_margin_side"][0] == "upper"
    assert summary["sigma_min"] == pytest.approx(float(sigma_min(robot, q_held[None])[0]), abs=1e-6)
    assert summary["sigma_min"] < 1e-6 and summary["sigma_min_t_s"] == 0.0
    free = np.degrees(joint_margins(robot, q_held[None])[0])
    np.testing.assert_allclose(summary["joint_margin_deg"][1:], free[1:], atol=0.05)


def test_a_q_start_next_to_a_limit_shows_in_the_run() -> None:
    """A line that starts with joint 3 0.05 deg above its lower limit (q_start there): the run's margin
    of joint 3 is that 0.05 deg, on the lower side, at t = 0."""
    robot = KR5()
    near = np.radians([10, 100, -67.95, 20, 40, 10])
    path = line(robot.fk(near), robot.fk(np.radians([-10, 90, -40, 0, 60, 0])), 0.25, name="near the limit")
    summary = run(path, q_start=near, rate=25).summary
    assert summary["joint_margin_deg"][2] == pytest.approx(0.05, abs=1e-6)
    assert summary["joint_margin_t_s"][2] == 0.0 and summary["joint_margin_side"][2] == "lower"


def _message(found: tuple[int, monitor.Stop] | None) -> str:
    """The message of what `monitor.check` found ("" for nothing)."""
    return "" if found is None else found[1].message


def test_monitor_names_a_controller_in_the_loop() -> None:
    """With a controller other than the plan's targets, infeasible and diverged messages name it and say
    to check it; the precomputed run's messages stay as they were."""
    t = np.arange(10) * 0.002
    max_speed = np.radians([154, 154, 228, 343, 384, 721])
    qpos, qvel, err = np.zeros((10, 6)), np.zeros((10, 6)), np.full(10, 3.0)
    fast = qvel.copy()
    fast[4, 2] = 1.5 * max_speed[2]
    message = _message(monitor.check(t, qpos, fast, err, [], max_speed, controller="mine"))
    assert message == (
        "infeasible: controller 'mine' in the loop drove joint 3 to 342 deg/s at t = 0.008 s, 1.50x the"
        " KR5's maximum 228 deg/s; check the controller (or slow the path down)"
    )
    off = err.copy()
    off[5] = 120.0
    message = _message(monitor.check(t, qpos, qvel, off, [], max_speed, controller="mine"))
    assert message == (
        "diverged: controller 'mine' in the loop drove the end-effector 120.0 mm off the path at"
        " t = 0.010 s (limit 100 mm); check the controller (or slow the path down)"
    )
    bad = qpos.copy()
    bad[2, 0] = np.nan
    message = _message(monitor.check(t, bad, qvel, err, [], max_speed, controller="mine"))
    assert message.endswith(
        "at t = 0.004 s with controller 'mine' in the loop; check the controller (or slow the path down)"
    )
    for default in (None, "precomputed"):
        message = _message(monitor.check(t, qpos, fast, err, [], max_speed, controller=default))
        assert message.endswith("; slow the path down (a lower speed or a longer duration)")
        message = _message(monitor.check(t, qpos, qvel, off, [], max_speed, controller=default))
        assert message == "diverged: the end-effector is 120.0 mm off the path at t = 0.010 s (limit 100 mm)"


def test_a_run_names_its_controller_when_it_diverges() -> None:
    """The Jacobian controller in the loop on a 0.05 mm error bound: the run stops naming it."""
    with pytest.raises(
        SimulationError, match=r"diverged: controller 'jacobian' in the loop drove the end-effector"
    ):
        run(rate=10, controller="jacobian", max_error_mm=0.05)


def test_the_log_maps_an_unnamed_file_and_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Past `SPILL_ROWS` a run's rows go to an unnamed file in the temporary folder: nothing is left in
    it, the log's arrays are plain writable arrays equal to an in-memory run's, and writing to one
    changes no other log."""
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    in_memory = run(rate=25)
    monkeypatch.setattr(log, "SPILL_ROWS", 300)
    a, b = run(rate=25), run(rate=25)
    assert list(tmp_path.iterdir()) == []
    assert isinstance(a.q.base, np.memmap) and not isinstance(in_memory.q.base, np.memmap)
    for name, value in in_memory.arrays().items():
        np.testing.assert_array_equal(a.arrays()[name], value, err_msg=name)
    assert type(a.q) is np.ndarray and a.q.flags.writeable and a.tick.dtype == np.int_
    a.q[:] = 0.0
    assert np.abs(b.q).max() > 0.1
    np.testing.assert_array_equal(run(rate=25).q, b.q)


@pytest.mark.parametrize("spill", [4, 100])
def test_row_file_reads_what_was_appended(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, spill: int
) -> None:
    """Chunks appended to a RowFile (spilled to its file, or not) read back and map back as they were;
    more than it holds is refused."""
    monkeypatch.setattr(log, "SPILL_ROWS", spill)
    rng = np.random.default_rng(7)
    widths = log.FIELD_WIDTHS
    chunks = [
        {name: rng.normal(size=(n,) if widths[name] == 1 else (n, widths[name])) for name in log.LOG_FIELDS}
        for n in (3, 0, 6)
    ]
    for chunk in chunks:
        chunk["tick"] = rng.integers(0, 100, size=len(chunk["t"]))
    with RowFile(10, tmp_path) as rows:
        for chunk in chunks:
            rows.append(chunk)
        read = [rows.read(log.LOG_FIELDS, a, b) for a, b in ((2, 7), (0, 9), (5, 20))]
        mapped = rows.arrays()
        with pytest.raises(ValueError, match="do not fit"):
            rows.append(chunks[2])
        assert (rows.file is not None) == (spill < 9)
    for name in log.LOG_FIELDS:
        whole = np.concatenate([chunk[name] for chunk in chunks])
        np.testing.assert_array_equal(mapped[name], whole, err_msg=name)
        for (a, b), got in zip(((2, 7), (0, 9), (5, 20)), read, strict=True):
            np.testing.assert_array_equal(got[name], whole[a:b], err_msg=name)


def test_log_files_are_streamed_in_chunks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Written a few rows at a time, the NPZ (KUKA columns too) and the CSV hold the log's rows."""
    monkeypatch.setattr(log, "CHUNK_ROWS", 300)
    monkeypatch.setattr(log, "SPILL_ROWS", 500)
    simlog = run(rate=25, log_path=tmp_path / "run", log_kuka=True)
    again = tmp_path / "again"
    simlog.write(again, kuka=True)
    axes, pose = log.kuka_columns(simlog.arrays())
    for base in (tmp_path / "run", again):
        with np.load(base.with_suffix(".npz")) as data:
            for name, value in simlog.arrays().items():
                np.testing.assert_array_equal(data[name], value, err_msg=name)
            np.testing.assert_array_equal(data["kuka_axes_deg"], axes)
            np.testing.assert_array_equal(data["kuka_pose_mm_deg"], pose)
            assert str(data["summary"]).startswith('{"pos_err_max_mm"')
        assert len(base.with_suffix(".csv").read_text().splitlines()) == len(simlog) + 1


def test_a_log_that_would_not_fit_in_the_temporary_folder_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """Less free space in the temporary folder than the spilled rows take: refused before the run,
    naming the folder and how to shorten the run; a run held in memory still runs; the budget's own
    refusal is unchanged."""

    class Usage:
        free = 10_000_000  # 10 MB

    monkeypatch.setattr(runner.shutil, "disk_usage", lambda folder: Usage())
    with pytest.raises(
        InputError,
        match=r"more than the 10 MB free in the temporary folder .* \(TMPDIR\): log one step in \d+ or fewer",
    ):
        run(settle=60.0)
    run(settle=60.0, decimation=20)  # 1,589 rows: held in memory, no file
    monkeypatch.undo()
    with pytest.raises(InputError, match=r"over the 1 MB budget for the log"):
        run(settle=60.0, log_budget_mb=1.0)


@pytest.mark.slow
def test_memory_stays_flat_when_every_step_is_kept(tmp_path: Path) -> None:
    """Every step kept: a run 50 times longer (100,000 rows, 39 MB of them) peaks within 15 MB of the
    short one, its rows in the temporary file."""
    code = (
        "import resource, sys; from kr5sim import run; run(settle=float(sys.argv[1]), rate=25); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"
    )
    peaks = [
        float(
            subprocess.run(
                [sys.executable, "-c", code, str(s)], capture_output=True, text=True, check=True, cwd=tmp_path
            ).stdout
        )
        for s in (4.0, 200.0)
    ]
    assert peaks[1] - peaks[0] < 15.0, peaks
