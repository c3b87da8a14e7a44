"""`kr5sim sweep --logs DIR`: a folder that cannot be written is refused before anything runs (exit 2,
nothing created), and a run whose log folder became unwritable mid-sweep is "lost" (exit 1, --resume
runs it again)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from kr5sim.app.cli import main
from kr5sim.app.sweep import execute
from kr5sim.errors import InputError

SPEC = """
name = "logs"
[[paths]]
builtin = "line"
[[methods]]
planner = "analytic"
[fixed]
rate = 10
"""


def _read_only(monkeypatch: pytest.MonkeyPatch, folder: Path) -> None:
    """`folder` (and what is in it) reads as not writable to os.access, as on a read-only file system
    (a chmod would not do: the tests may run as root)."""
    real = os.access

    def access(path: object, mode: int, *args: object, **kwargs: object) -> bool:
        inside = Path(str(path)).resolve().is_relative_to(folder.resolve())
        return False if inside and mode & os.W_OK else real(path, mode, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(os, "access", access)


def test_an_unwritable_logs_folder_is_refused_before_anything_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """--logs under a read-only folder: exit 2, one line naming --logs and the folder, no results file
    and no log folder made."""
    (tmp_path / "s.toml").write_text(SPEC, encoding="utf-8")
    ro = tmp_path / "ro"
    ro.mkdir()
    _read_only(monkeypatch, ro)
    out = tmp_path / "o.csv"
    code = main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--logs", str(ro / "logs")])
    err = capsys.readouterr().err
    assert code == 2
    assert "--logs" in err and "not writable" in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob("o.*")) and not (ro / "logs").exists()


def test_a_logs_folder_is_not_made_when_the_sweep_is_refused_for_its_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An --out that exists (no --resume or --force) refuses the sweep, and its --logs folder is not
    created."""
    (tmp_path / "s.toml").write_text(SPEC, encoding="utf-8")
    out = tmp_path / "o.csv"
    out.write_text("x\n", encoding="utf-8")
    code = main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--logs", str(tmp_path / "logs")])
    assert code == 2, capsys.readouterr().err
    assert not (tmp_path / "logs").exists()


def test_a_log_target_that_became_unwritable_is_lost() -> None:
    """The run's refusal of its log target because the folder is not writable (log_path), and an
    EROFS while writing, are the machine's failures ("lost"); another log_path refusal is the run's."""
    gone = InputError("the folder /x is not writable", arg="log_path", value="/x/run")
    assert execute.status_of(gone) == "lost"
    assert execute.status_of(OSError(30, "Read-only file system")) == "lost"
    assert execute.status_of(InputError("the file name must end in .npz", arg="log_path")) == "input"
