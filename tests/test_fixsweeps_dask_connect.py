"""`--engine dask --scheduler ADDRESS` that cannot be reached (nothing listening, tls:// without dask's
TLS configuration): one line "cannot reach the dask scheduler at ADDRESS: ...", exit 2, and no results
file (not even a header-only OUT.partial.csv that would block the rerun)."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from kr5sim.app.cli import main
from kr5sim.app.sweep import engine

pytest.importorskip("distributed")

SPEC = """
name = "unreachable"
[[paths]]
builtin = "line"
[[methods]]
planner = "analytic"
"""


def _closed_port() -> int:
    """A loopback port with nothing listening (bound, then closed)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.parametrize("scheme", ["tcp", "tls"])
def test_an_unreachable_scheduler_is_one_line_exit_2_and_no_file(
    scheme: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A scheduler address with nothing listening (tcp, tried for a shortened connect time) or tls://
    without a TLS configuration: exit 2, one line naming the address, nothing written next to --out."""
    monkeypatch.setattr(engine, "CONNECT_S", 0.5)
    monkeypatch.delenv("DASK_DISTRIBUTED__COMM__TLS__CA_FILE", raising=False)
    (tmp_path / "s.toml").write_text(SPEC, encoding="utf-8")
    address = f"{scheme}://127.0.0.1:{_closed_port()}"
    out = tmp_path / "out" / "o.csv"
    code = main(
        ["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--engine", "dask", "--scheduler", address]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert f"cannot reach the dask scheduler at {address}: " in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()
    if scheme == "tls":
        assert "TLS configuration" in err
