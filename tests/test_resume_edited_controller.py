"""`--resume` after a user controller's file was edited runs that controller's rows again (their
run_id hashes the file's source) and keeps the others."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from kr5sim.app.sweep import results

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = (ROOT / "examples" / "dls_controller.py").read_text(encoding="utf-8")

SPEC = """
name = "edited controller"
seed = 1
[[paths]]
builtin = "line"
[[methods]]
planner = "analytic"
[[methods]]
controller = "dls.py:DampedLeastSquares"
[fixed]
rate = 10
"""


def _sweep(folder: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "kr5sim", "sweep", "spec.toml", "--out", "out.csv", "--workers", "1"]
    return subprocess.run([*command, *extra], capture_output=True, text=True, timeout=120, cwd=folder)


def test_an_edited_controller_runs_again_on_resume(tmp_path: Path) -> None:
    """A finished sweep, then the example controller's file edited (a comment) and --resume: the
    controller's row is run again (a new run_id), the planner's row is kept, and stderr says why."""
    (tmp_path / "spec.toml").write_text(SPEC, encoding="utf-8")
    (tmp_path / "dls.py").write_text(EXAMPLE, encoding="utf-8")
    first = _sweep(tmp_path)
    assert first.returncode == 0, first.stderr
    _, before = results.read_rows(tmp_path / "out.csv")
    (tmp_path / "dls.py").write_text(EXAMPLE + "\n# edited\n", encoding="utf-8")
    (tmp_path / "out.partial.csv").unlink(missing_ok=True)
    again = _sweep(tmp_path, "--resume")
    assert again.returncode == 0, again.stderr
    assert "1 rows whose run changed" in again.stderr
    _, after = results.read_rows(tmp_path / "out.csv")
    by_index = {r["index"]: r for r in before}, {r["index"]: r for r in after}
    assert (
        by_index[0][0]["run_id"] == by_index[1][0]["run_id"]
        and by_index[0][0]["pid"] == by_index[1][0]["pid"]
    )
    assert by_index[0][1]["run_id"] != by_index[1][1]["run_id"]
    assert by_index[1][1]["status"] == "ok"
