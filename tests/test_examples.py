"""The runnable examples run: the Python script plans, simulates and renders (a smoke test), and the
task files load."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import imageio
import imageio.v3 as iio
import pytest

from kr5sim import load_path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.slow
def test_python_example_plans_simulates_and_renders(tmp_path: Path) -> None:
    """examples/plan_simulate_render.py writes a still and a video of the requested size."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "plan_simulate_render.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "max tracking error" in done.stdout
    assert iio.imread(tmp_path / "circle.png").shape == (180, 320, 3)
    with imageio.get_reader(tmp_path / "circle.mp4", format="ffmpeg") as reader:  # its len() is inf
        frames = [frame.shape for frame in reader]
    assert len(frames) >= 4 * 15 and set(frames) == {(180, 320, 3)}  # over 4 s at 15 frames/s


def test_task_files_load() -> None:
    """Every examples/*.toml is a valid task file."""
    tasks = sorted(EXAMPLES.glob("*.toml"))
    assert tasks
    for task in tasks:
        assert load_path(str(task)).length > 0


def test_benchmark_scripts_import() -> None:
    """Every benchmarks/*.py imports what it names from kr5sim (tests/test_benchmarks.py runs each one)."""
    import ast
    import importlib

    for script in sorted((EXAMPLES.parent / "benchmarks").glob("*.py")):
        for node in ast.walk(ast.parse(script.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("kr5sim"):
                module = importlib.import_module(node.module or "")
                for alias in node.names:
                    assert hasattr(module, alias.name) or importlib.util.find_spec(
                        f"{node.module}.{alias.name}"
                    ), f"{script.name}: {node.module}.{alias.name}"


def test_arc_weld_example_welds_its_seam(tmp_path: Path) -> None:
    """examples/arc_weld.py: the seam in its BASE frame with the torch; the known load tracks to a
    tenth of a millimetre, the unknown one does not; a still of the weld."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "arc_weld.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    known, unknown = (line for line in done.stdout.splitlines() if line.startswith("torch load"))
    err = [float(line.split("max ")[1].split(" mm")[0]) for line in (known, unknown)]
    assert err[0] < 0.2 < 1.0 < err[1]
    assert iio.imread(tmp_path / "arc_weld.png").shape == (270, 480, 3)
