"""Nothing is lost: outputs are checked before they replace good ones, sets of files are replaced as a
set (also by concurrent writers), a full disk names the file and keeps the earlier output, and a
run's memory does not grow with its length."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from kr5sim import InputError, SimulationError, run

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, cwd: Path, limit_bytes: int | None = None) -> subprocess.CompletedProcess[str]:
    """Run Python code in a fresh process; with `limit_bytes`, no file it (or ffmpeg) writes may grow
    beyond that (RLIMIT_FSIZE: writes fail with EFBIG, as on a full disk)."""

    def limit() -> None:
        if limit_bytes is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # fail the write instead of killing the process
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
        preexec_fn=limit,
    )


def _cli(args: list[str], cwd: Path, limit_bytes: int | None = None) -> subprocess.CompletedProcess[str]:
    code = f"import sys; from kr5sim.app.cli import main; sys.exit(main({args!r}))"
    return _python(code, cwd, limit_bytes)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_failed_run_never_replaces_a_good_log(tmp_path: Path) -> None:
    """A run that stops early writes L.failed.*; the good L.* from before stay byte for byte."""
    run(rate=25, log_path=tmp_path / "L")
    good = _snapshot(tmp_path)
    with pytest.warns(Warning), pytest.raises(SimulationError) as err:
        run("circle", speed=4.0, accel=5.0, rate=50, log_path=tmp_path / "L")
    assert [p.name for p in err.value.written] == ["L.failed.csv", "L.failed.npz", "L.failed.json"]
    after = _snapshot(tmp_path)
    assert {k: after[k] for k in good} == good
    assert sorted(after) == sorted([*good, "L.failed.csv", "L.failed.json", "L.failed.npz"])


def _consistent(base: Path) -> tuple[float, str]:
    """The set's rate and summary text, after checking that its three files come from one run."""
    summary = json.loads(base.with_suffix(".json").read_text())
    with np.load(base.with_suffix(".npz")) as npz:
        assert json.loads(str(npz["summary"])) == summary
        rows = len(npz["t"])
    assert len(base.with_suffix(".csv").read_text().splitlines()) == rows + 1 == summary["logged_steps"] + 1
    return summary["rate_hz"], json.dumps(summary)


def test_concurrent_writers_of_one_log_leave_one_whole_set(tmp_path: Path) -> None:
    """Two processes writing the same log name over and over: every set found afterwards is whole."""
    code = """
        import sys
        from kr5sim import run
        log = run(rate=float(sys.argv[1]) if len(sys.argv) > 1 else 25.0, settle=0.0)
        for _ in range(6):
            log.write("shared")
    """
    procs = []
    for rate in ("20", "40"):
        writer = f"import sys; sys.argv = ['x', '{rate}']\n" + textwrap.dedent(code)
        procs.append(subprocess.Popen([sys.executable, "-c", writer], cwd=tmp_path))
    for proc in procs:
        assert proc.wait(timeout=120) == 0
    rate, _ = _consistent(tmp_path / "shared")
    assert rate in (20.0, 40.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shared.csv", "shared.json", "shared.npz"]


@pytest.mark.slow
def test_a_full_disk_while_encoding_keeps_the_earlier_video(tmp_path: Path) -> None:
    """With writes failing past 30 kB (as on a full disk), `run --video` exits 2 naming the video, and
    the earlier good video is unchanged; no temporary file is left."""
    args = ["run", "--speed", "1", "--accel", "4", "--settle", "0", "--size", "320x180", "--video", "v.mp4"]
    assert _cli(args, tmp_path).returncode == 0
    good = (tmp_path / "v.mp4").read_bytes()
    assert len(good) > 30_000
    done = _cli(args, tmp_path, limit_bytes=30_000)
    assert done.returncode == 2, done.stderr
    assert "v.mp4" in done.stderr and "Traceback" not in done.stderr
    assert (tmp_path / "v.mp4").read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_a_full_disk_while_logging_names_the_file_and_keeps_the_earlier_log(tmp_path: Path) -> None:
    """With writes failing past 100 kB, `run --log L` exits 2 naming the log file; the earlier L.* stay."""
    run(rate=25, log_path=tmp_path / "L")
    good = _snapshot(tmp_path)
    done = _cli(["run", "--log", "L"], tmp_path, limit_bytes=100_000)
    assert done.returncode == 2
    assert "cannot write L.csv" in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert _snapshot(tmp_path) == good


def _peak_rss_mb(settle: float, tmp_path: Path) -> float:
    """Peak memory [MB] of a fresh process that simulates the paper's line with `settle` s after it,
    logging every 100th step."""
    code = f"""
        import resource
        from kr5sim import run
        log = run(settle={settle}, decimation=100, rate=25)
        print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, log.summary["physics_steps"])
    """
    done = _python(code, tmp_path)
    assert done.returncode == 0, done.stderr
    return float(done.stdout.split()[0])


def test_memory_does_not_grow_with_the_run_length(tmp_path: Path) -> None:
    """A run 50 times longer (about 100,000 physics steps more) peaks within 15 MB of the short one."""
    short, long = _peak_rss_mb(4.0, tmp_path), _peak_rss_mb(200.0, tmp_path)
    assert long - short < 15.0, (short, long)


def test_a_run_whose_log_would_not_fit_is_refused_before_it_starts() -> None:
    """`settle=1e6` keeps 5e8 rows: refused at once, saying how long the run is and how to shorten it."""
    refusal = r"decimation=1: the run is 500,00[0-9],[0-9]{3} physics steps.*log one step in \d+ or fewer"
    with pytest.raises(InputError, match=refusal):
        run(settle=1e6)


def test_an_interrupted_paper_keeps_the_earlier_report_and_videos(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`kr5sim paper` writes its report and videos as one set: an interrupt while rendering leaves the
    earlier report, figure and videos byte for byte, and no temporary file."""
    from kr5sim.app import paper, report

    result = paper.run(repeats=1)
    for name in paper.VIDEO_FILES:
        (tmp_path / name).write_bytes(b"an earlier video")
    report.write_report(result, tmp_path)
    before = _snapshot(tmp_path)

    def interrupted(paths: list[Path], progress: object = None, **_: object) -> dict[str, object]:
        paths[0].write_bytes(b"half a video")
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "render_videos", interrupted)
    with pytest.raises(KeyboardInterrupt):
        report.publish(result, tmp_path)
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT])
@pytest.mark.slow
def test_signals_during_a_render_leave_no_temporary_file(tmp_path: Path, sig: signal.Signals) -> None:
    """SIGTERM, SIGHUP and SIGQUIT while a video renders: exit 130, the earlier video intact, nothing else."""
    (tmp_path / "v.mp4").write_bytes(b"an earlier video")
    code = "import sys; from kr5sim.app.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["run", "--path", "circle", "--speed", "0.1", "--video", "v.mp4", "--size", "160x90"]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True
    )
    deadline = 60.0
    while deadline > 0 and not any(".kr5sim-" in p.name for p in tmp_path.iterdir()):
        time.sleep(0.05)  # wait until the video is being written
        deadline -= 0.05
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]
    assert (tmp_path / "v.mp4").read_bytes() == b"an earlier video"


@pytest.mark.slow
def test_a_closed_stderr_changes_nothing_but_the_messages(tmp_path: Path) -> None:
    """With stderr closed, a still is rendered (exit 0) and a bad option still exits 2."""

    def close_stderr() -> None:
        os.close(2)

    code = "import sys; from kr5sim.app.cli import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    still = ["run", "--speed", "1", "--accel", "4", "--settle", "0", "--still", "s.png", "--size", "160x90"]
    for args, expected in ((still, 0), (["run", "--log", "/"], 2)):
        done = subprocess.run(
            [sys.executable, "-c", code, *args], cwd=tmp_path, env=env, preexec_fn=close_stderr, timeout=120
        )
        assert done.returncode == expected, args
    assert (tmp_path / "s.png").is_file()


def test_temporaries_of_a_killed_writer_are_removed_by_the_next_write(tmp_path: Path) -> None:
    """A temporary file whose process is gone (a SIGKILL) is removed when its target is written again;
    one of a live process is kept."""
    from kr5sim.files import write_text

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".out.txt.kr5sim-{dead.pid}-abc123.tmp.txt"
    live = tmp_path / f".out.txt.kr5sim-{os.getppid()}-def456.tmp.txt"
    stale.write_text("left by a killed run")
    live.write_text("being written")
    write_text(tmp_path / "out.txt", "new")
    assert not stale.exists() and live.exists()
    assert (tmp_path / "out.txt").read_text() == "new"


def test_after_a_termination_signal_nothing_is_committed(tmp_path: Path) -> None:
    """A signal's KeyboardInterrupt can be swallowed (raised inside a callback); the stop it asked for
    is kept, so the outputs finished after it are discarded, not renamed into place."""
    from kr5sim import files

    files.request_stop()
    try:
        with files.StagedSet([tmp_path / "out.csv"]) as staged:
            staged.temps[0].write_text("finished after the signal", encoding="utf-8")
            with pytest.raises(KeyboardInterrupt):
                staged.commit()
    finally:
        files.request_stop(False)
    assert list(tmp_path.iterdir()) == []
