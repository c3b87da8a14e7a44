"""Every script under benchmarks/ runs headless at its smallest size (`--smoke`) and prints its table or
ratio lines; a script whose optional extra is absent says so in one line (exit 2, or its other rows)."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
HELPERS = ("_common.py", "opw_model.py")  # imported by the scripts, not run
NUMBER = r"-?\d[\d,]*(?:\.\d*)?"  # 1,234 and 0.25, and numpy's 27.

# script: a regex its stdout with --smoke must match (its table's or its ratio's line)
PRINTS = {
    "bench_cell.py": rf"\| the cell's 2 obstacles \| \d+ \| {NUMBER} \|\n(.|\n)*cell at 50 Hz: max / rms",
    "bench_controller_host.py": rf"\n  hosted +{NUMBER} ms +\({NUMBER}x; same states bit for bit\)",
    "bench_ik.py": rf"kr5sim ik \(check=False\) / opw reach\(limits\) = {NUMBER}x",
    "bench_memory.py": rf"\n +0\.25 +[\d,]+ +{NUMBER} +{NUMBER} +{NUMBER} +{NUMBER}\n",
    "bench_moves.py": r"\n\| 8 \| .*\(\d+\.\d\dx\) \| \d+\.\d\d \|\n",
    "bench_overlay.py": rf"with / without, median of the repeats' pairs = {NUMBER}",
    "bench_planners.py": rf"slowest 800-step run: {NUMBER} ms the joint angles",
    "bench_render.py": rf"pipeline / bare = {NUMBER} \(target >= 0\.9",
    "bench_sim.py": rf"runner / bare loop = {NUMBER}x",
    "bench_sweep.py": r"digests equal \(1 and 2 workers\): True",
    "bench_targets.py": rf"\n\| paper 100-step line, plan\(\.\.\., 'clik'\) \| {NUMBER} ms \|",
    "collision_coverage.py": rf"3 obstacles, \d+ pairs, +40 samples: +{NUMBER} us per sample",
    "kr5_accel_limits.py": rf"MAX_ACCEL = \[{NUMBER}(, {NUMBER}){{5}}\]",
    "mink_table.py": rf"\n\| `--controller mink` \| {NUMBER} / {NUMBER} \|\n",
    "torque_limits.py": rf"over 50 poses: \[ *{NUMBER}( +{NUMBER}){{5}}\]",
    "torque_ptp_plan.py": r"override 1\.0: before: over 1\.0 \d/3 .*after: max \d\.\d{4}",
    "torque_ptp_runs.py": rf"rate 50\.0: 2 runs \(\d+ skipped .*, peak ratio max {NUMBER} median {NUMBER}",
    "tracking_table.py": rf"\n\| line \| analytic \| {NUMBER} / {NUMBER} \| {NUMBER} / {NUMBER} \|\n",
}
NEEDS = {"bench_ik.py": "py_opw_kinematics", "mink_table.py": "mink"}  # the extras their tables need
FAST = {
    "bench_ik.py",
    "bench_moves.py",
    "kr5_accel_limits.py",
    "torque_ptp_plan.py",
}  # under a second; the rest slow

# runs a script with the named modules absent (None in sys.modules: importing them raises ImportError)
WITHOUT = (
    "import runpy, sys; sys.modules.update(dict.fromkeys(sys.argv[1].split(','))); sys.argv = sys.argv[2:];"
    " sys.path.insert(0, sys.argv[0].rpartition('/')[0]); runpy.run_path(sys.argv[0], run_name='__main__')"
)


def headless() -> dict[str, str]:
    """This process's environment without a display or a chosen GL backend: the scripts choose it."""
    gone = ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")
    return {k: v for k, v in os.environ.items() if k not in gone}


def run(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    """`python ARGS` in `cwd`, headless (plus `env`), its output captured."""
    return subprocess.run(
        [sys.executable, *args],
        capture_output=True,
        text=True,
        env={**headless(), **env},
        cwd=cwd,
        timeout=600,
    )


def scripts() -> list[str]:
    """The runnable scripts under benchmarks/."""
    return sorted(p.name for p in BENCHMARKS.glob("*.py") if p.name not in HELPERS)


def test_every_script_has_a_smoke_case() -> None:
    """Each script under benchmarks/ is in PRINTS (a new one needs its smoke run's line), FAST of them."""
    assert scripts() == sorted(PRINTS) and FAST | set(NEEDS) <= set(PRINTS)


@pytest.mark.parametrize("name", [*scripts(), *HELPERS])
def test_kr5sim_is_imported_before_anything_that_may_import_mujoco(name: str) -> None:
    """The script's first import outside the standard library is _common or kr5sim (it sets MUJOCO_GL)."""
    tree = ast.parse((BENCHMARKS / name).read_text(encoding="utf-8"))
    modules = []
    for node in tree.body:
        if isinstance(node, ast.Import):
            modules += [alias.name.split(".")[0] for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            modules.append(node.module.split(".")[0])
    outside = [m for m in modules if m not in sys.stdlib_module_names and m != "__future__"]
    assert outside[0] in ("_common", "kr5sim"), outside


@pytest.mark.parametrize(
    "name",
    [pytest.param(name, marks=[] if name in FAST else [pytest.mark.slow]) for name in sorted(PRINTS)],
)
def test_script_runs_headless_at_its_smallest_size(name: str, tmp_path: Path) -> None:
    """The script with --smoke, MUJOCO_GL unset and no display, exits 0 and prints its table."""
    if name in NEEDS and importlib.util.find_spec(NEEDS[name]) is None:
        pytest.skip(f"{NEEDS[name]} is not installed (the tests below run the script without it)")
    done = run([str(BENCHMARKS / name), "--smoke"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    assert re.search(PRINTS[name], done.stdout), done.stdout


def test_a_script_needing_an_absent_extra_says_so_in_one_line(tmp_path: Path) -> None:
    """bench_ik.py without py-opw-kinematics prints one line naming it and its pip command, and exits 2."""
    done = run(["-c", WITHOUT, "py_opw_kinematics", str(BENCHMARKS / "bench_ik.py"), "--smoke"], tmp_path)
    assert done.returncode == 2
    assert done.stderr == "bench_ik.py needs py-opw-kinematics: pip install 'kr5sim[bench]'\n"
    assert done.stdout == ""


def test_an_option_needing_an_absent_extra_exits_2(tmp_path: Path) -> None:
    """mink_table.py --gains (mink's own table) without mink says so in one line and exits 2."""
    done = run(
        ["-c", WITHOUT, "mink", str(BENCHMARKS / "mink_table.py"), "--smoke", "--gains", "5"], tmp_path
    )
    assert (done.returncode, done.stderr) == (2, "mink_table.py needs mink: pip install 'kr5sim[mink]'\n")


@pytest.mark.slow
def test_bench_targets_without_opw_runs_its_other_rows(tmp_path: Path) -> None:
    """bench_targets.py without py-opw-kinematics runs the rows that need none and says what it left out."""
    done = run(
        ["-c", WITHOUT, "py_opw_kinematics", str(BENCHMARKS / "bench_targets.py"), "--smoke"], tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stderr == (
        "bench_targets.py needs py-opw-kinematics: pip install 'kr5sim[bench]';"
        " rows 1-3 against opw left out, as with --no-opw\n"
    )
    assert re.search(PRINTS["bench_targets.py"], done.stdout), done.stdout
    assert "reach(joint_limits)" not in done.stdout and "batch_inverse" not in done.stdout


def test_a_script_that_cannot_render_says_so_in_one_line(tmp_path: Path) -> None:
    """bench_render.py with rendering disabled prints one line saying why and what to do, and exits 2."""
    done = run([str(BENCHMARKS / "bench_render.py"), "--smoke"], tmp_path, MUJOCO_GL="disable")
    assert (done.returncode, done.stdout) == (2, "")
    assert done.stderr == (
        "bench_render.py cannot render: rendering is disabled (MUJOCO_GL='disable'):"
        " set MUJOCO_GL=egl or osmesa\n"
    )


@pytest.mark.slow
def test_mink_table_without_mink_leaves_its_row_out(tmp_path: Path) -> None:
    """mink_table.py without mink prints the other rows and one line saying the mink row is left out."""
    done = run(["-c", WITHOUT, "mink", str(BENCHMARKS / "mink_table.py"), "--smoke"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr == "mink_table.py needs mink: pip install 'kr5sim[mink]'; its row left out\n"
    assert "`--controller clik` |" in done.stdout and "`--controller mink`" not in done.stdout


def test_a_broken_extra_names_why_it_did_not_import(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """require() of a module that is installed but whose own import fails says why, in the same one line."""
    (tmp_path / "broken_extra.py").write_text("import not_installed_dependency_of_it\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    monkeypatch.setattr(sys, "argv", ["bench_x.py"])
    common = importlib.import_module("_common")
    with pytest.raises(SystemExit) as info:
        common.require("broken_extra", "bench")
    assert info.value.code == 2
    assert capsys.readouterr().err == (
        "bench_x.py needs broken_extra: pip install 'kr5sim[bench]'"
        " (broken_extra did not import: No module named 'not_installed_dependency_of_it')\n"
    )
