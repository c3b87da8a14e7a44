"""MuJoCo's own warnings reach the user as kr5sim warnings, never as a MUJOCO_LOG.TXT in the working
directory or a raw stderr line."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from kr5sim.errors import Kr5simWarning
from kr5sim.kinematics import model

UNSTABLE = "<mujoco><worldbody><body><joint/><geom size='0.1'/></body></worldbody></mujoco>"


def _blow_up() -> None:
    m = mujoco.MjModel.from_xml_string(UNSTABLE)
    d = mujoco.MjData(m)
    d.qvel[0] = np.inf
    mujoco.mj_step(m, d)


def test_an_unstable_step_is_a_kr5sim_warning_and_writes_no_log_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """MuJoCo's warning of a NaN velocity arrives as a Kr5simWarning and in MUJOCO_MESSAGES; no file."""
    monkeypatch.chdir(tmp_path)
    with pytest.warns(Kr5simWarning, match="MuJoCo: Nan, Inf or huge value in QVEL"):
        _blow_up()
    assert "QVEL" in model.MUJOCO_MESSAGES[-1]
    assert list(tmp_path.iterdir()) == []


def test_a_warning_filtered_into_an_error_does_not_escape_mujoco(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With warnings as errors, the callback keeps the message and the step returns normally."""
    monkeypatch.chdir(tmp_path)
    before = len(model.MUJOCO_MESSAGES)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _blow_up()
    assert len(model.MUJOCO_MESSAGES) == min(before + 1, model.MUJOCO_MESSAGES.maxlen or 0)
    assert list(tmp_path.iterdir()) == []


def test_a_fresh_process_prints_no_raw_mujoco_line(tmp_path: Path) -> None:
    """In a new interpreter that imports kr5sim, MuJoCo's warning is one Python warning line on stderr."""
    code = (
        "import kr5sim.kinematics, mujoco, numpy as np\n"
        f"m = mujoco.MjModel.from_xml_string({UNSTABLE!r})\n"
        "d = mujoco.MjData(m); d.qvel[0] = np.inf; mujoco.mj_step(m, d)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONWARNINGS": "default"},
        check=True,
    )
    assert "WARNING: Nan" not in done.stderr + done.stdout  # MuJoCo's own line
    assert "Kr5simWarning: MuJoCo: Nan, Inf or huge value in QVEL" in done.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
