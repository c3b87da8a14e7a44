"""A user's own controllers in the loop: examples/dls_controller.py from the command line by file path,
a module from the working directory, a function with options; every way a controller can fail stops
the run cleanly (exit code 2, one message naming the tick, the controller and the reason, no
traceback), and through the Python API a SimulationError carries the log up to that tick."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import kr5sim
from kr5sim.errors import InputError, SimulationError
from kr5sim.sim import ResolvedRate, Tick, simulate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "dls_controller.py"
DLS_MAX_MM = (
    2 * 1.27
)  # twice the max error of the line at 10 Hz, ideal plant, at gain 0.5 per tick (1.266 mm; 1.170 at 17 1/s)

# controllers that track (resolved-rate) until tick 5, then fail in one way each
BAD = """
import time

import numpy as np

from kr5sim.sim import ResolvedRate

_track = ResolvedRate()


def _at_5(tick, answer):
    return answer() if tick.k == 5 else _track(tick)


def boom(tick):
    if tick.k == 5:
        raise RuntimeError("boom")
    return _track(tick)


def nan(tick):
    return _at_5(tick, lambda: np.full(6, np.nan))


def short(tick):
    return _at_5(tick, lambda: np.zeros(3))


def word(tick):
    return _at_5(tick, lambda: "six numbers")


def slow(tick):
    return _at_5(tick, lambda: time.sleep(0.3) or tick.previous)


def hang(tick):
    while tick.k == 5:
        pass
    return _track(tick)


def scaled(tick, scale=1.0):
    return tick.previous + scale * (_track(tick) - tick.previous)


class Strict:
    def __init__(self, limit=1.0):
        if limit <= 0:
            raise ValueError(f"limit must be positive, got {limit}")

    def __call__(self, tick):
        return _track(tick)


NOT_CALLABLE = 3
"""


def kr5sim_run(cwd: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """`kr5sim run ARGS` in a fresh process in `cwd`."""
    return subprocess.run(
        [sys.executable, "-m", "kr5sim", "run", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def clean_failure(done: subprocess.CompletedProcess[str], *words: str) -> str:
    """Exit code 2, nothing on stdout, no traceback, and one error line on stderr holding `words`."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr, done.stderr
    assert done.stdout == ""
    errors = [line for line in done.stderr.splitlines() if ": error: " in line]
    assert len(errors) == 1, done.stderr
    for word in words:
        assert word in errors[0], (word, errors[0])
    return errors[0]


@pytest.fixture
def bad_dir(tmp_path: Path) -> Path:
    (tmp_path / "bad.py").write_text(BAD, encoding="utf-8")
    return tmp_path


@pytest.fixture(scope="module")
def dls() -> Any:
    """examples/dls_controller.py as a module."""
    found = importlib.util.spec_from_file_location("dls_controller_example", EXAMPLE)
    assert found is not None and found.loader is not None
    module = importlib.util.module_from_spec(found)
    found.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def line_plan() -> kr5sim.Plan:
    """The paper's line at 10 Hz (constant speed), planned analytically."""
    path = kr5sim.load_path("line")
    return kr5sim.plan(kr5sim.KR5(), kr5sim.sample(path, rate=10), "analytic")


# ---------------------------------------------------------------------------------- working controllers


def test_example_controller_by_file_path_from_the_cli() -> None:
    """The example's class, named by its file path, tracks the line at 10 Hz within its bound; the
    summary names the controller by its spec."""
    spec = "examples/dls_controller.py:DampedLeastSquares"
    done = kr5sim_run(ROOT, "--controller", spec, "--controller-option", "gain=17", "--rate", "10", "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)["summary"]
    assert summary["controller"] == spec
    assert summary["stopped"] is None
    assert 0 < summary["pos_err_max_mm"] < DLS_MAX_MM


def test_example_controller_corrects_the_open_loop_drift(dls: Any) -> None:
    """Through the API: the DLS controller's error is that of resolved-rate (same gain) within 10 %,
    and an order of magnitude under the open-loop jacobian's; its `name` is the summary's."""
    runs = {
        name: kr5sim.run("line", rate=10, controller=c, max_error_mm=None).summary
        for name, c in (("dls", dls.DampedLeastSquares()), ("rr", "resolved-rate"), ("jac", "jacobian"))
    }
    assert runs["dls"]["controller"] == "dls"
    assert runs["dls"]["pos_err_max_mm"] == pytest.approx(runs["rr"]["pos_err_max_mm"], rel=0.1)
    assert 10 * runs["dls"]["pos_err_max_mm"] < runs["jac"]["pos_err_max_mm"]


def test_example_controller_null_space_pushes_away_from_the_limits(dls: Any) -> None:
    """With no path to follow (zero increment, no error) the step is the null-space one: toward the
    joint ranges' centres, and none without damping (J is square and regular, its null space empty)."""
    robot = kr5sim.KR5()
    q = np.deg2rad([140.0, 150.0, 90.0, 300.0, 120.0, -300.0])  # near the upper limits (A6 the lower)
    pose = robot.fk(q)
    zero = np.zeros(6)
    tick = Tick(3, 0.3, 0.3, 0.4, q, zero, pose, zero, pose, zero, q, 0.1, False, robot, None)  # type: ignore[arg-type]
    step = dls.DampedLeastSquares(damping=0.3, limit_gain=0.5)(tick) - q
    lo, hi = robot.joint_limits.T
    descent = -(q - (lo + hi) / 2) / ((hi - lo) / 2) ** 2  # the joint-limit cost's descent direction
    assert np.linalg.norm(step) > 1e-6 and np.dot(step, descent) > 0
    np.testing.assert_allclose(dls.DampedLeastSquares(damping=0.0)(tick), q, atol=1e-12)


@pytest.mark.parametrize(
    ("options", "word"),
    [
        ({"gain": 150.0}, "gain"),
        ({"damping": -1}, "damping"),
        ({"limit_gain": float("nan")}, "limit_gain"),
        ({"gain": "high"}, "gain"),
        ({"damping": True}, "damping"),
    ],
)
def test_example_controller_checks_its_options(dls: Any, options: dict[str, Any], word: str) -> None:
    with pytest.raises(ValueError, match=word):
        dls.DampedLeastSquares(**options)


def test_module_from_the_working_directory(tmp_path: Path) -> None:
    """MODULE:ATTR imports MODULE from the working directory: a class holding the start configuration
    (the arm stays where it is: the error is the path's length)."""
    (tmp_path / "my_ctl.py").write_text(
        "class Hold:\n    def __call__(self, tick):\n        return tick.previous\n", encoding="utf-8"
    )
    done = kr5sim_run(tmp_path, "--controller", "my_ctl:Hold", "--rate", "10", "--allow-error", "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)["summary"]
    assert summary["controller"] == "my_ctl:Hold"
    assert summary["pos_err_final_mm"] > 100  # it held: the line's end is far from its start


def test_function_controller_with_an_option_and_one_it_does_not_take(bad_dir: Path) -> None:
    done = kr5sim_run(
        bad_dir, "--controller", "bad.py:scaled", "--controller-option", "scale=1.0", "--rate", "10"
    )
    assert done.returncode == 0, done.stderr
    assert "bad.py:scaled" in done.stdout
    done = kr5sim_run(bad_dir, "--controller", "bad.py:scaled", "--controller-option", "gain=0.5")
    clean_failure(done, "--controller", "bad.py:scaled", "'gain'")


def test_class_controller_with_an_option_it_does_not_take() -> None:
    spec = "examples/dls_controller.py:DampedLeastSquares"
    done = kr5sim_run(ROOT, "--controller", spec, "--controller-option", "speed=2")
    clean_failure(done, spec, "speed")


def test_class_controller_refusing_an_option_value(bad_dir: Path) -> None:
    """A class's own check of an option's value (ValueError) is a clean error naming it."""
    done = kr5sim_run(bad_dir, "--controller", "bad.py:Strict", "--controller-option", "limit=-1")
    clean_failure(done, "bad.py:Strict", "limit must be positive")


def test_dataclass_controller_by_file_path(tmp_path: Path) -> None:
    (tmp_path / "dc.py").write_text(
        "from __future__ import annotations\nfrom dataclasses import dataclass\n\n\n@dataclass\n"
        "class Ctl:\n    gain: float = 0.5\n\n    def __call__(self, tick):\n        return tick.previous\n",
        encoding="utf-8",
    )
    assert kr5sim_run(tmp_path, "--controller", "dc:Ctl", "--allow-error").returncode == 0  # from the cwd
    done = kr5sim_run(tmp_path, "--controller", "dc.py:Ctl", "--allow-error")
    assert done.returncode == 0, done.stderr


# ---------------------------------------------------------------------------------- failing controllers


@pytest.mark.parametrize(
    ("attr", "flags", "reason"),
    [
        ("boom", [], "raised RuntimeError: boom"),
        ("nan", [], "NaN"),
        ("short", [], "shape (3,)"),
        ("word", [], "'six numbers', not six numbers"),
        ("slow", ["--tick-budget", "0.1"], "0.1 s"),
        ("hang", ["--tick-budget", "0.2"], "took longer than 0.2 s"),
    ],
)
def test_a_failing_controller_stops_the_run_at_its_tick(
    bad_dir: Path, attr: str, flags: list[str], reason: str
) -> None:
    """Each failure at tick 5 ends the run there: exit 2, one line naming the tick, the controller and
    why; a hung controller is interrupted (the run ends in seconds)."""
    spec = f"bad.py:{attr}"
    tic = time.perf_counter()
    done = kr5sim_run(bad_dir, "--controller", spec, "--rate", "10", *flags, timeout=60)
    assert time.perf_counter() - tic < 30
    clean_failure(done, "tick 5", f"controller {spec!r}", reason)


@pytest.mark.parametrize("answer", [["0.1"] * 6, np.zeros(6) + 1j], ids=["strings", "complex"])
def test_an_answer_that_is_not_real_numbers_is_refused(line_plan: kr5sim.Plan, answer: Any) -> None:
    with pytest.raises(SimulationError, match="at tick 2 "):
        simulate(line_plan, controller=_fails_at(2, lambda tick: answer))


@pytest.mark.parametrize(
    ("spec", "reason"),
    [
        ("broken.py:f", "importing broken.py failed: SyntaxError"),
        ("broken:f", "importing broken failed: SyntaxError"),
        ("bad.py:nosuch", "has no attribute 'nosuch'"),
        ("bad.py:NOT_CALLABLE", "is not callable"),
        ("nofile.py:f", "no file nofile.py"),
        ("no_such_module:f", "importing no_such_module failed: ModuleNotFoundError"),
        ("nosuch", "unknown controller 'nosuch'"),
    ],
)
def test_a_controller_that_cannot_be_loaded(bad_dir: Path, spec: str, reason: str) -> None:
    (bad_dir / "broken.py").write_text("def f(tick:\n    return tick.previous\n", encoding="utf-8")
    clean_failure(kr5sim_run(bad_dir, "--controller", spec), "--controller", reason)


# ---------------------------------------------------------------------------------- the Python API


def _fails_at(k: int, failure: Any) -> Any:
    track = ResolvedRate()

    def controller(tick: Tick) -> Any:
        return failure(tick) if tick.k == k else track(tick)

    return controller


def _raise(tick: Tick) -> None:
    raise RuntimeError("boom")


@pytest.mark.parametrize(
    ("failure", "reason"),
    [
        (_raise, "raised RuntimeError: boom"),
        (lambda tick: np.full(6, np.inf), "NaN or inf"),
        (lambda tick: [0.0] * 3, "shape (3,)"),
        (lambda tick: "q", "not six numbers"),
    ],
)
def test_simulate_raises_with_the_log_up_to_the_failing_tick(
    line_plan: kr5sim.Plan, failure: Any, reason: str
) -> None:
    """simulate's SimulationError names the tick and the reason; its log runs to the tick (with
    linear interpolation tick 12's target is asked for at tick 11, t = 1.1 s)."""
    with pytest.raises(SimulationError, match="at tick 12 ") as caught:
        simulate(line_plan, controller=_fails_at(12, failure))
    assert reason in str(caught.value)
    log = caught.value.log
    assert log is not None and len(log.t) > 0
    assert 1.0 < log.t[-1] < 1.1 + 1e-9
    assert log.summary["stopped"] == str(caught.value)
    assert np.isfinite(log.q).all()


def test_simulate_names_the_controller(line_plan: kr5sim.Plan, dls: Any) -> None:
    """A controller object's `name` is the one messages use; a function's is its name."""

    class Failing(dls.DampedLeastSquares):  # type: ignore[misc]
        name = "my-dls"

        def __call__(self, tick: Tick) -> Any:
            if tick.k == 3:
                raise ArithmeticError("diverged")
            return super().__call__(tick)

    with pytest.raises(SimulationError, match=r"controller 'my-dls' at tick 3 .*ArithmeticError: diverged"):
        simulate(line_plan, controller=Failing())
    with pytest.raises(SimulationError, match=r"controller '_raise' at tick 0 "):
        simulate(line_plan, controller=_raise)


def test_simulate_fails_at_the_first_tick_with_an_empty_log(line_plan: kr5sim.Plan) -> None:
    with pytest.raises(SimulationError, match="at tick 0 ") as caught:
        simulate(line_plan, controller=_raise)
    assert caught.value.log is not None and len(caught.value.log.t) == 0


def test_simulate_overrunning_its_budget(line_plan: kr5sim.Plan) -> None:
    def spin(tick: Tick) -> None:
        while True:
            pass

    tic = time.perf_counter()
    with pytest.raises(SimulationError, match=r"at tick 4 .*took longer than 0.2 s") as caught:
        simulate(line_plan, controller=_fails_at(4, spin), tick_budget_s=0.2)
    assert time.perf_counter() - tic < 10
    assert len(caught.value.log.t) > 0


@pytest.mark.parametrize("controller", ["precomputed", "resolved-rate"])
def test_a_built_in_controller_has_no_tick_budget(line_plan: kr5sim.Plan, controller: str) -> None:
    """kr5sim's own controllers are not timed (a loaded machine must not stop them); a user's
    controller with the same budget is."""
    log = simulate(line_plan, controller=controller, plant="realistic", tick_budget_s=1e-9)
    assert not log.summary["stopped"]
    overrun = r"at tick 0 .*(took longer than 1e-09 s|over the 1e-09 s budget)"
    with pytest.raises(SimulationError, match=overrun):
        simulate(line_plan, controller=lambda tick: tick.q_plan, plant="realistic", tick_budget_s=1e-9)


def test_simulate_writes_the_failed_log_files(line_plan: kr5sim.Plan, tmp_path: Path) -> None:
    """With log_path a failed run writes `<log_path>.failed.*` (and not the run's own names)."""
    base = tmp_path / "run"
    with pytest.raises(SimulationError, match="at tick 8 ") as caught:
        simulate(line_plan, controller=_fails_at(8, _raise), log_path=base)
    written = sorted(Path(p).name for p in caught.value.written)
    assert written == ["run.failed.csv", "run.failed.json", "run.failed.npz"]
    assert all(Path(p).is_file() for p in caught.value.written)
    assert sorted(p.name for p in tmp_path.iterdir()) == written
    saved = json.loads((tmp_path / "run.failed.json").read_text(encoding="utf-8"))
    assert "tick 8" in json.dumps(saved)
    rows = (tmp_path / "run.failed.csv").read_text(encoding="utf-8").strip().splitlines()
    assert len(rows) - 1 == len(caught.value.log.t)


def test_options_to_a_controller_object_are_refused(line_plan: kr5sim.Plan, dls: Any) -> None:
    with pytest.raises(InputError, match="takes no options"):
        simulate(line_plan, controller=dls.DampedLeastSquares(), controller_options={"gain": 0.1})
