"""KRL out of the other commands: `kr5sim sweep report` writes each worst run's path as a KRL program,
and `kr5sim compare --krl` the compared task; loading either back gives the same path."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_sweep_cli import SPEC

from kr5sim.app.cli import main
from kr5sim.krl import load
from kr5sim.planning import load_path, sample


def _same_path(program_file: Path, task: str) -> None:
    """The program's path samples like the task's (positions within 1e-6 mm)."""
    back = sample(load(program_file).path, steps=40).pose[:, :3, 3]
    ours = sample(load_path(task), steps=40).pose[:, :3, 3]
    assert np.abs(back - ours).max() * 1e3 < 1e-6


def test_the_sweep_report_writes_the_worst_runs_as_krl(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each worst run's path is krl/R<run_id>.src beside the report, counted once, and it loads back
    to that path."""
    spec = tmp_path / "small.toml"
    spec.write_text(SPEC, encoding="utf-8")
    out = tmp_path / "small.csv"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--json"]) == 0
    capsys.readouterr()
    folder = tmp_path / "report"
    assert main(["sweep", "report", str(out), "--out", str(folder)]) == 0
    said = capsys.readouterr().out
    assert "as KRL programs" in said and str(folder / "krl") in said
    programs = sorted((folder / "krl").glob("R*.src"))
    assert programs and all(p.with_suffix(".dat").is_file() for p in programs)
    assert f"as KRL programs: {len(programs)} in" in said  # each program counted once
    text = (folder / "report.md").read_text(encoding="utf-8")
    for program in programs:
        run_id = program.stem[1:]
        line = next(line for line in text.splitlines() if f"| {run_id} |" in line)
        task = line.split("`kr5sim run --path ")[1].split()[0]
        _same_path(program, task)


def test_compare_writes_its_task_as_krl(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`compare --krl` adds the task's NAME.src and NAME.dat to the folder; they load back to it."""
    out = tmp_path / "cmp"
    args = ["compare", "planner=analytic", "rate=10", "--no-video", "--krl", "--settle", "0", "--json"]
    assert main([*args, "--out", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["path"] == "line"
    assert (out / "line.src").is_file() and (out / "line.dat").is_file()
    _same_path(out / "line.src", "line")
