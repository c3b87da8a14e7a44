"""The folders the picture commands write: `kr5sim paper --no-videos` leaves one consistent set, a full
disk leaves no temporary file (nor a temporary of a temporary) and names the file, `kr5sim compare`
writes a folder named by its configurations, labels a run by the speed it ran at, and the viewer's
GLFW process dies with the process that started it."""

from __future__ import annotations

import copy
import errno
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import pytest

from kr5sim.app import paper, report
from kr5sim.app.cli import main
from kr5sim.app.compare import MAX_FOLDER, compare, folder_name, peak_speed
from kr5sim.errors import Kr5simWarning

Capture = pytest.CaptureFixture[str]


@pytest.fixture(scope="module")
def experiments() -> paper.PaperResult:
    """The paper's experiments, once (one repeat)."""
    return paper.run(repeats=1)


@pytest.fixture
def fast_paper(experiments: paper.PaperResult, monkeypatch: pytest.MonkeyPatch) -> None:
    """`kr5sim paper` with its experiments run once for the module (a copy each time: the report
    gets the videos' entries)."""
    monkeypatch.setattr(paper, "run", lambda repeats=5, robot=None: copy.deepcopy(experiments))


def fake_render(paths, progress=None, workers=None, meanwhile=None, plots=()):  # type: ignore[no-untyped-def]
    """`paper.render_videos` without rendering: bytes into every video and plot file."""
    if meanwhile:
        meanwhile()
    for p in (*paths, *plots):
        Path(p).write_bytes(b"a video or a plot")
    return {
        video[:-4]: {"file": video, "plot": plot, "pos_err_max_mm": 0.0, "pos_err_rms_mm": 0.0}
        for video, plot in zip(paper.VIDEO_FILES, paper.PLOT_FILES, strict=True)
    }


def test_paper_without_videos_leaves_one_set(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Capture, fast_paper: None
) -> None:
    """After a run with videos, `--no-videos` removes that run's videos and plots (kr5sim's names
    only, and says so): the folder holds the new report alone, and a file of the user's stays."""
    monkeypatch.setattr(report, "render_videos", fake_render)
    out = tmp_path / "out"
    assert main(["paper", "--out", str(out), "--repeats", "1", "--jobs", "1"]) == 0
    assert {p.name for p in out.iterdir()} == {*report.REPORT_FILES, *paper.VIDEO_FILES, *paper.PLOT_FILES}
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["paper", "--out", str(out), "--repeats", "1", "--no-videos"]) == 0
    assert {p.name for p in out.iterdir()} == {*report.REPORT_FILES, "notes.txt"}
    assert "removed the earlier run's line_analytic.mp4" in capsys.readouterr().out
    assert "videos" not in (out / "report.json").read_text()


def test_paper_without_videos_keeps_files_it_did_not_write(
    tmp_path: Path, capsys: Capture, fast_paper: None
) -> None:
    """Files that only share the videos' and plots' names (no earlier report lists them) stay."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "circle_jacobian.png").write_text("my notes")
    (out / "line_analytic.mp4").write_text("my video")
    assert main(["paper", "--out", str(out), "--repeats", "1", "--no-videos"]) == 0
    assert (out / "circle_jacobian.png").read_text() == "my notes"
    assert (out / "line_analytic.mp4").read_text() == "my video"
    assert "removed" not in capsys.readouterr().out


def no_space(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")  # as a write on a full disk: no file named


def test_a_full_disk_leaves_no_temporary_and_names_the_plot(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Capture, fast_paper: None
) -> None:
    """A run's plot that cannot be written (ENOSPC inside kr5sim.plot_run's own atomic write, into
    the set's temporary file): exit 2, one line naming the plot's file, no file left in the folder."""
    import matplotlib.figure

    import kr5sim.viz

    def fake_video(log: object, path: Path, **options: object) -> None:
        Path(path).write_bytes(b"a video")

    monkeypatch.setattr(kr5sim.viz, "encode_video", fake_video)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", no_space)
    monkeypatch.setattr(report, "plot_figure5", lambda result, target: Path(target).write_bytes(b"figure"))
    out = tmp_path / "out"
    assert main(["paper", "--out", str(out), "--repeats", "1", "--jobs", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert re.search(rf"cannot write {re.escape(str(out))}/circle_\w+\.png: No space left on device", err[0])
    assert list(out.iterdir()) == []


def test_a_full_disk_in_the_report_names_the_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Capture, fast_paper: None
) -> None:
    """The report's own files on a full disk (an error that names no file): exit 2, the report's file
    named, nothing left in the folder."""
    monkeypatch.setattr(Path, "write_text", no_space)
    out = tmp_path / "out"
    assert main(["paper", "--out", str(out), "--repeats", "1", "--no-videos"]) == 2
    err = capsys.readouterr().err
    assert f"cannot write {out / 'report.md'}: No space left on device" in err
    assert list(out.iterdir()) == []


POOL = """
    import errno, sys, time
    from pathlib import Path
    import matplotlib.figure
    import kr5sim.viz
    from kr5sim.app.cli import main

    out = Path(sys.argv[1])
    started = out.parent / "plotting"
    save = matplotlib.figure.Figure.savefig

    def video(log, path, label=None, **options):
        if label == "circle, analytic":  # fails once the other worker is inside its plot's write
            deadline = time.monotonic() + 60
            while not started.exists() and time.monotonic() < deadline:
                time.sleep(0.05)
            raise OSError(errno.ENOSPC, "No space left on device")
        Path(path).write_bytes(b"a video")

    def savefig(self, target, *args, **kwargs):
        if "circle_jacobian" in str(target):  # writing the plot: ended there by the pool's terminate
            started.touch()
            time.sleep(120)
        return save(self, target, *args, **kwargs)

    kr5sim.viz.encode_video = video  # the forked workers have these too
    matplotlib.figure.Figure.savefig = savefig
    sys.exit(main(["paper", "--out", str(out), "--repeats", "1", "--jobs", "2"]))
"""


@pytest.mark.slow
def test_a_full_disk_while_another_worker_writes_its_plot_leaves_nothing(tmp_path: Path) -> None:
    """`kr5sim paper` in two render processes: one fails (ENOSPC) while the other is inside its plot's
    atomic write (a temporary of the set's temporary) and is ended: exit 2, the failed video named,
    no file at all left in the folder (before: `..circle_jacobian.png.kr5sim-...tmp.png.kr5sim-...`)."""
    out = tmp_path / "out"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(POOL), str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert done.returncode == 2, done.stderr
    assert f"cannot write {out}/circle_analytic.mp4: No space left on device" in done.stderr
    assert (tmp_path / "plotting").exists()  # the other worker was writing its plot
    assert list(out.iterdir()) == []


def test_leftovers_of_ended_processes_are_removed(tmp_path: Path) -> None:
    """`paper.remove_leftovers`: a temporary of a temporary of a set's plot whose process has ended is
    removed; one of a running process, a file of the user's and the outer temporary stay."""
    ended = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    dead = int(ended.stdout)
    outer = ".circle_jacobian.png.kr5sim-1-abc.tmp.png"
    names = [
        f".{outer}.kr5sim-{dead}-x1.tmp.png",
        f".{outer}.kr5sim-{os.getpid()}-x2.tmp.png",
        "mine.png",
        outer,
    ]
    for name in names:
        (tmp_path / name).write_bytes(b"")
    assert paper.remove_leftovers(tmp_path) == [tmp_path / names[0]]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names[1:])


README_COMPARES = [
    (["planner=analytic", "planner=jacobian,rate=10"], "circle"),
    (["servo=pd-id", "servo=pd"], "line"),
    (["believed_payload=known", "believed_payload=none"], "line"),
]


def test_the_docs_comparisons_get_folders_of_their_own() -> None:
    """The docs' three `compare` commands (guide/outputs.md) write three folders, named by what they
    compare."""
    names = [folder_name(configs, path) for configs, path in README_COMPARES]
    assert names == [
        "circle_planner=analytic_vs_planner=jacobian-rate=10",
        "line_servo=pd-id_vs_servo=pd",
        "line_believed_payload=known_vs_believed_payload=none",
    ]


@pytest.mark.parametrize(
    ("configs", "path"),
    [
        (["label=../../etc/passwd", "planner=jacobian"], "line"),
        (["label=a b/c\\d:e*f", "label=\u00e9t\u00e9 \U0001f600"], "../tasks/my task.toml"),
        (["...", ".."], ".."),
        ([f"planner=analytic,label={'x' * 300}", f"planner=jacobian,label={'x' * 300}"], "circle"),
    ],
)
def test_a_folder_name_is_safe_and_bounded(configs: list[str], path: str) -> None:
    """Letters, digits and - _ = . only, never "..", not empty, at most MAX_FOLDER characters; two
    long names that differ only past the cut still differ."""
    name = folder_name(configs, path)
    assert re.fullmatch(r"[A-Za-z0-9_=.-]+", name) and ".." not in name and name not in (".", "-")
    assert len(name) <= MAX_FOLDER
    assert folder_name([*configs[:-1], configs[-1] + "y"], path) != name


def test_compare_writes_into_a_folder_named_by_its_configurations(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Capture
) -> None:
    """Without --out: renders/compare/<path>_<config>_vs_<config>; with --out: there."""
    monkeypatch.chdir(tmp_path)
    args = ["compare", "servo=pd-id", "servo=pd", "--speed", "2", "--settle", "0.1", "--no-video"]
    assert main(args) == 0
    folder = tmp_path / "renders" / "compare" / "line_servo=pd-id_vs_servo=pd"
    assert (folder / "compare.json").is_file() and str(
        folder.relative_to(tmp_path)
    ) in capsys.readouterr().out
    assert main([*args, "--out", "here"]) == 0
    assert (tmp_path / "here" / "compare.json").is_file()


def test_a_speed_the_run_did_not_reach_is_not_its_label() -> None:
    """speed=2 and speed=4 on the line with 1 m/s^2 ramps both peak at sqrt(a L) = 0.91 m/s: each
    label shows the speed its run reached (and the one asked), with a warning; a run that reaches
    its speed keeps its label."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        comparison = compare(["speed=2", "speed=4", "speed=0.25"], "line", accel=1.0, settle=0.1)
    for label, log in zip(comparison.labels[:2], comparison.logs[:2], strict=True):
        reached = peak_speed(log)
        assert reached is not None and reached < 1.0
        assert label.startswith(f"{reached:.3g} m/s (asked ")
    assert comparison.labels[0] != comparison.labels[1]
    assert comparison.labels[2] == "0.25 m/s"
    said = [str(w.message) for w in caught if issubclass(w.category, Kr5simWarning)]
    assert len(said) == 2 and "asked for 4 m/s" in said[1]


CHILD = """
    import sys, time
    from kr5sim.viz.viewer import die_with_parent
    if not die_with_parent(int(sys.argv[1])):
        sys.exit(3)
    print("ready", flush=True)
    time.sleep(120)
"""
PARENT = """
    import subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(__import__("os").getpid())],
                             stdout=sys.stdout)
    print(child.pid, flush=True)
    time.sleep(120)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_the_viewers_process_dies_with_its_parent() -> None:
    """`viewer.die_with_parent`, as the viewer's GLFW process calls it: when the process that started
    it is killed (SIGKILL: no clean-up of its own), it ends too (no display needed)."""
    parent = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(PARENT), textwrap.dedent(CHILD)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert parent.stdout is not None
        said = sorted(parent.stdout.readline().strip() for _ in range(2))  # the child's pid, and "ready"
        assert said[1] == "ready"
        child = int(said[0])
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 30
        while alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(child)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()


def alive(pid: int) -> bool:
    """Whether process `pid` runs (a zombie, ended but not yet reaped, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_configurations_that_differ_only_in_dropped_characters_get_their_own_folders() -> None:
    """Labels in other scripts, slashes against colons, odd bytes: each comparison its own folder
    (a digest of the texts ends a name whose texts had characters the name cannot hold)."""
    pairs = [
        (["planner=analytic,label=日本"], ["planner=analytic,label=中国"]),
        (["controller=a/b.py:X"], ["controller=a:b.py:X"]),
    ]
    for one, other in pairs:
        assert folder_name(one) != folder_name(other)
    odd = folder_name(["controller=c\udcff.py:Laggy,label=" + "y" * 90])  # a file name's undecodable byte
    assert len(odd) <= MAX_FOLDER and ".." not in odd
    assert folder_name(["planner=analytic", "planner=jacobian,rate=10"], "circle") == (
        "circle_planner=analytic_vs_planner=jacobian-rate=10"
    )
