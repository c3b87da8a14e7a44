"""The local engine's --workers: capped at 4x the usable cores (with a note) and at the runs to do;
an absurd value is refused with the limit."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from kr5sim.app.cli import main
from kr5sim.app.sweep import engine, execute
from kr5sim.app.sweep.results import read_rows

META = {"spec": "test", "spec_digest": "w" * 16, "seed": 0, "runs": 12}


def pid_row(run: dict[str, Any]) -> dict[str, Any]:
    """A run's row without running it: its message the worker's pid."""
    return execute.failed_row(run, "ok", str(os.getpid()))


def _runs(n: int) -> list[dict[str, Any]]:
    path = {"kind": "builtin", "name": "line", "label": "line"}
    return [{"index": i, "path": path, "rate": 10.0 + i, "run_id": f"{i:016x}"} for i in range(n)]


def test_workers_are_capped_at_four_per_core_with_a_note(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One usable core and --workers 10 over 12 runs: at most 4 worker processes ran them, and a note
    says so."""
    monkeypatch.setattr(engine, "usable_cores", lambda: 1)
    notes: list[str] = []
    engine.run_sweep(
        _runs(12), tmp_path / "o.csv", META, workers=10, chunk=1, execute_fn=pid_row, notify=notes.append
    )
    pids = {row["message"] for row in read_rows(tmp_path / "o.csv")[1]}
    assert 1 <= len(pids) <= engine.PER_CORE
    assert f"{engine.PER_CORE} worker processes, {engine.PER_CORE}x the usable cores (not 10)" in notes


def test_workers_are_capped_at_the_runs() -> None:
    """Two runs and --workers 3 (cores enough): a pool of two."""
    local = engine._Local(3, pid_row, None, lambda note: None, runs=2)
    assert local.size == min(2, engine.PER_CORE * engine.usable_cores())
    local.close(kill=False)


def test_absurd_workers_are_refused_with_the_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--workers 100000: exit 2 before anything runs, naming the limit."""
    spec = tmp_path / "s.toml"
    spec.write_text('[[paths]]\nbuiltin = "line"\n', encoding="utf-8")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o.csv"), "--workers", "100000"]) == 2
    assert f"at most {engine.MAX_WORKERS:,}" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()
