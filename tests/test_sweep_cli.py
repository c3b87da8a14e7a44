"""`kr5sim sweep` end to end: a small spec run from the command line, its report, resume, dry run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from kr5sim.app.cli import main

SPEC = """
name = "small"
seed = 1
[[paths]]
builtin = "line"
[[paths]]
generator = "random_lines"
count = 3
box = [[0.5, 1.1], [-0.5, 0.5], [0.5, 1.3]]
length = [0.2, 0.5]
[[methods]]
planner = "analytic"
criterion = "first3"
[[methods]]
planner = "jacobian"
[axes]
rate = [10, 25]
[fixed]
accel = 1.0
"""


@pytest.fixture
def spec(tmp_path: Path) -> Path:
    file = tmp_path / "small.toml"
    file.write_text(SPEC, encoding="utf-8")
    return file


def test_a_sweep_runs_reports_and_resumes(
    spec: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "small.csv"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["runs"] == 16 and first["skipped"] == 0
    assert main(["sweep", str(spec), "--out", str(out), "--resume", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["skipped"] == 16 and again["digest"] == first["digest"]
    assert main(["sweep", str(spec), "--out", str(tmp_path / "one.csv"), "--workers", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["digest"] == first["digest"]  # 1 worker, 2 workers: the same
    folder = tmp_path / "report"
    assert main(["sweep", "report", str(out), "--out", str(folder)]) == 0
    capsys.readouterr()
    text = (folder / "report.md").read_text(encoding="utf-8")
    assert "| analytic (first3) | 8 |" in text and "| jacobian | 8 |" in text
    line = next(line for line in text.splitlines() if "kr5sim run --path" in line and ".toml" in line)
    command = line.split("`kr5sim ")[1].split("`")[0].split()
    assert Path(command[2]).is_file()  # a generated path, written as a task file to reproduce the run
    reported = float(line.split(" mm |")[0].rsplit("| ", 1)[1])  # the row's max error, as the report has it
    assert main([*command, "--json"]) == 0
    again = json.loads(capsys.readouterr().out)["summary"]["pos_err_max_mm"]
    assert again == pytest.approx(reported, rel=1e-3)  # the report shows 4 significant digits


def test_dry_run_estimates_and_bad_specs_exit_2(
    spec: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sweep", str(spec), "--dry-run", "--json"]) == 0
    dry = json.loads(capsys.readouterr().out)
    assert dry["estimate"]["runs"] == 16 and dry["estimate"]["cpu_seconds"] > 0 and len(dry["first"]) == 5
    bad = tmp_path / "bad.toml"
    bad.write_text(SPEC.replace("rate = [10, 25]", "rates = [10, 25]"), encoding="utf-8")
    assert main(["sweep", str(bad)]) == 2
    assert "rates" in capsys.readouterr().err
    assert main(["sweep", "report"]) == 2


def test_the_shipped_study_spec_loads() -> None:
    root = Path(__file__).resolve().parents[1]
    study = str(root / "examples" / "sweeps" / "paper_methods.toml")
    command = [sys.executable, "-m", "kr5sim", "sweep", study, "--dry-run", "--json"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["estimate"]["runs"] == 8400


def test_logs_write_each_runs_log_set_and_change_nothing_else(
    spec: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sweep", str(spec), "--out", str(tmp_path / "a.csv"), "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)["digest"]
    logs = tmp_path / "logs"
    assert main(["sweep", str(spec), "--out", str(tmp_path / "b.csv"), "--logs", str(logs), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["digest"] == plain
    assert len(list(logs.glob("*.json"))) == 16 and len(list(logs.glob("*.csv"))) == 16


FAILING = """
name = "failure classes"
seed = 3
[[paths]]
builtin = "line"
[[paths]]
task = "far.toml"       # runs out of reach
[[paths]]
task = "floor.toml"     # runs into the floor
[[methods]]
planner = "analytic"
[[methods]]
planner = "jacobian"    # singular on its way out of reach
[[methods]]
controller = "CONTROLLER"
[axes]
speed = [0.25, 3.0]     # 3 m/s at constant speed: beyond the joints
rate = [25, 1000]       # 1000 Hz: above the physics rate
[fixed]
accel = 0
"""


def test_every_failure_class_of_a_purpose_built_spec_gets_its_status(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    line = 'start = [{}]\nspeed = 0.1\n[[moves]]\ntype = "line"\nto = [{}]\n'
    (tmp_path / "far.toml").write_text(line.format("0.9, 0, 1.0, 0, 0, 180", "2.5, 0, 1.0, 0, 0, 180"))
    (tmp_path / "floor.toml").write_text(line.format("0.9, 0, 0.6, 0, 180, 0", "0.9, 0, 0.02, 0, 180, 0"))
    (tmp_path / "boom.py").write_text("def boom(tick):\n    raise RuntimeError('boom')\n")
    spec = tmp_path / "classes.toml"
    spec.write_text(FAILING.replace("CONTROLLER", f"{tmp_path / 'boom.py'}:boom"), encoding="utf-8")
    out = tmp_path / "classes.csv"
    assert main(["sweep", str(spec), "--out", str(out)]) == 0
    capsys.readouterr()
    from kr5sim.app.sweep import results

    _, rows = results.read_rows(out)
    found = {row["status"]: row for row in rows}
    assert {"ok", "unreachable", "planning", "collision", "infeasible", "controller", "input"} <= set(found)
    assert "is unreachable" in found["unreachable"]["message"] and found["unreachable"]["path"] == "far"
    assert "hits floor" in found["collision"]["message"] and found["collision"]["path"] == "floor"
    assert found["infeasible"]["message"].startswith("infeasible:")
    assert "boom" in found["controller"]["message"] and "physics rate" in found["input"]["message"]
    assert "singular" in found["planning"]["message"] and found["planning"]["planner"] == "jacobian"
