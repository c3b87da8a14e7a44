"""A disk full at the very start of `kr5sim sweep` (the results header cannot be written): the error
names the results file and the exit code is 1, as for any failed write of the results."""

from __future__ import annotations

import errno
from pathlib import Path
from typing import Any

import pytest

from kr5sim.app.cli import main
from kr5sim.app.sweep import results

SPEC = """
name = "full"
[[paths]]
builtin = "line"
[[methods]]
planner = "analytic"
"""


def test_a_full_disk_at_the_header_names_the_file_and_exits_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The header's write fails with ENOSPC and no file name (as a write to an open file does): stderr
    names --out, exit 1, and no results file, stream or lock is left."""

    def full(target: Path, meta: dict[str, Any], rows: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results, "_write_csv", full)
    (tmp_path / "s.toml").write_text(SPEC, encoding="utf-8")
    out = tmp_path / "small" / "o.csv"
    code = main(["sweep", str(tmp_path / "s.toml"), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert f"cannot write {out}: No space left on device" in err
    assert sorted(p.name for p in out.parent.iterdir()) == []
