"""A SIGTERM while the dask engine's LocalCluster starts: the sweep stops with its one line and exit
130, without the tracebacks distributed prints when a half-started cluster is closed at exit."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("distributed")

SPEC = """
name = "stopped"
[[paths]]
builtin = "line"
[[methods]]
planner = "analytic"
"""

# the sweep, its first Nanny sending this process SIGTERM as it starts (while the cluster starts)
SCRIPT = """
import os, signal, sys
import distributed.nanny
start = distributed.nanny.Nanny.start_unsafe
async def stopped(self):
    os.kill(os.getpid(), signal.SIGTERM)
    return await start(self)
distributed.nanny.Nanny.start_unsafe = stopped
from kr5sim.app.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow
def test_a_stop_while_the_local_cluster_starts_is_quiet(tmp_path: Path) -> None:
    """SIGTERM from inside the cluster's start: exit 130, stderr the one "interrupted" line."""
    (tmp_path / "s.toml").write_text(SPEC, encoding="utf-8")
    command = [sys.executable, "-c", SCRIPT, "sweep", "s.toml", "--out", "o.csv", "--engine", "dask"]
    done = subprocess.run(
        [*command, "--workers", "1"], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.returncode == 130, done.stderr
    assert done.stderr.strip().splitlines() == ["kr5sim sweep: interrupted"], done.stderr
