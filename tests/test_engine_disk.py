"""A full disk, without root: a run whose `--logs` files cannot be written (ENOSPC injected in the
worker) is a "lost" row, the sweep goes on and exits 1 naming the lost rows; a results stream that
cannot be written stops the sweep at once with exit 1 naming the file; after space is freed,
`--resume` ends with the digest of the sweep run in one go."""

from __future__ import annotations

import errno
import json
from pathlib import Path
from typing import Any

import pytest

from kr5sim.app.cli import main
from kr5sim.app.sweep import execute, results
from kr5sim.files import StagedSet

Capture = pytest.CaptureFixture[str]

SPEC = """
name = "small"
seed = 1
[[paths]]
builtin = "line"
[axes]
rate = [10, 20, 25, 40, 50]
"""


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A spec of five quick runs and its uninterrupted digest."""
    folder = tmp_path_factory.mktemp("small")
    spec = folder / "small.toml"
    spec.write_text(SPEC, encoding="utf-8")
    assert main(["sweep", str(spec), "--out", str(folder / "whole.csv"), "--workers", "2"]) == 0
    return spec, str(results.read_rows(folder / "whole.csv")[0]["digest"])


def _resume(spec: Path, out: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> dict[str, Any]:
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--resume", "--json", *extra]) == 0
    outcome: dict[str, Any] = json.loads(capsys.readouterr().out)
    return outcome


def test_environmental_errors_are_lost_not_errors() -> None:
    """ENOSPC, EDQUOT, EROFS, EIO, also as the cause of another error, are "lost"; others are not."""
    for number in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO):
        assert execute.status_of(OSError(number, "no")) == "lost"
    try:
        try:
            raise OSError(errno.ENOSPC, "No space left on device", "x.csv")
        except OSError:
            raise RuntimeError("the log could not be written") from None
    except RuntimeError as wrapped:
        assert execute.status_of(wrapped) == "lost"
    assert execute.status_of(OSError(errno.EACCES, "denied")) == "error"
    assert "lost" in results.STATUSES


def test_a_full_disk_under_the_logs_loses_that_row_and_resume_runs_it_again(
    small: tuple[Path, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Capture
) -> None:
    """The log set of one run cannot be written: its row is "lost", the four others are ok, exit 1
    with a line naming one lost row and --resume; freed, --resume completes to the same digest."""
    spec, whole = small
    out, logs = tmp_path / "t.csv", tmp_path / "logs"
    commit = StagedSet.commit

    def full(self: StagedSet, *args: Any, **kwargs: Any) -> Any:
        if any(t.parent == logs and t.stem == victim for t in self.targets):  # the victim's log set
            raise OSError(errno.ENOSPC, "No space left on device", str(self.targets[0]))
        return commit(self, *args, **kwargs)

    from kr5sim.app.sweep import spec as spec_module

    victim = spec_module.expand(spec_module.load_spec(spec))[2]["run_id"]
    monkeypatch.setattr(StagedSet, "commit", full)
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--logs", str(logs), "--workers", "2"]) == 1
    err = capsys.readouterr().err
    assert "1 row was lost" in err and "--resume" in err and "Traceback" not in err
    _, rows = results.read_rows(out)
    assert [r["status"] for r in rows] == ["ok", "ok", "lost", "ok", "ok"]
    assert "No space left on device" in rows[2]["message"]
    monkeypatch.setattr(StagedSet, "commit", commit)  # space freed
    outcome = _resume(spec, out, capsys, "--logs", str(logs))
    assert outcome["digest"] == whole and outcome["done"] == 1 and outcome["lost"] == 0


def test_a_results_stream_that_cannot_be_written_stops_the_sweep(
    small: tuple[Path, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Capture
) -> None:
    """The third row's write fails (ENOSPC): exit 1 at once, naming the stream; the two rows flushed
    stay; freed, --resume completes to the same digest."""
    spec, whole = small
    out = tmp_path / "t.csv"
    write, written = results.RowWriter.write, list[int]()

    def full(self: results.RowWriter, row: dict[str, Any]) -> None:
        if len(written) == 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.stream))
        written.append(row["index"])
        write(self, row)

    monkeypatch.setattr(results.RowWriter, "write", full)
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--chunk", "1"]) == 1
    err = capsys.readouterr().err
    stream = results.stream_path(out)
    assert f"cannot write {stream}: No space left on device" in err and "--resume" in err
    assert "Traceback" not in err and not out.exists()
    assert sorted(r["index"] for r in results.read_rows(stream)[1]) == sorted(written)
    monkeypatch.setattr(results.RowWriter, "write", write)  # space freed
    outcome = _resume(spec, out, capsys)
    assert outcome["digest"] == whole and outcome["skipped"] == 2
