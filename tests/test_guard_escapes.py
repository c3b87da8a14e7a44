"""User code that once escaped the controller guard: a BaseException, GeneratorExit, sys.exit,
os._exit, a crash, a hang in C code, a controller that catches the alarm or sets its own SIGALRM
handler, a hang in __init__ or reset(), a non-daemon thread. A controller file runs in its controller
host (`kr5sim.sim.host`): each of these ends as one clear error (exit 2 from the command line, a
SimulationError or InputError from kr5sim.run) within its budget, and its process is gone after."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import kr5sim
from kr5sim.app.cli import main
from kr5sim.app.cli import view as view_command
from kr5sim.errors import InputError, Kr5simWarning, SimulationError
from kr5sim.sim import ResolvedRate, Tick, simulate
from kr5sim.sim.host import SETUP_ENV, isolated

TICK_BUDGET = 0.3  # [s] in these tests
SETUP_BUDGET = "0.5"  # [s] the import and construction, and reset()

# one module, each controller failing at tick 3 in its own way; each writes its process id at import
ESCAPES = """
import collections, ctypes, faulthandler, itertools, os, signal, sys, threading, time
from pathlib import Path

from kr5sim.sim import ResolvedRate

Path("pid.txt").write_text(str(os.getpid()))
_track = ResolvedRate()


class Mine(BaseException):
    pass


def _at_3(tick, fail):
    if tick.k == 3:
        fail()
    return _track(tick)


def _raise(exc):
    raise exc


def base(tick):
    return _at_3(tick, lambda: _raise(Mine("not an Exception")))


def generator_exit(tick):
    return _at_3(tick, lambda: _raise(GeneratorExit("closed")))


def sys_exit(tick):
    return _at_3(tick, lambda: sys.exit(3))


def hard_exit(tick):
    return _at_3(tick, lambda: os._exit(5))


def crash(tick):
    faulthandler.disable()  # pytest's dump of the child's stack would only be noise here
    return _at_3(tick, lambda: ctypes.string_at(0))


def c_loop(tick):
    return _at_3(tick, lambda: collections.deque(itertools.repeat(None), maxlen=0))


def sleep_in_c(tick):
    return _at_3(tick, lambda: ctypes.CFUNCTYPE(None)(lambda: time.sleep(60))())


def own_alarm(tick):
    def spin():
        signal.signal(signal.SIGALRM, lambda *_: None)
        while True:
            pass

    return _at_3(tick, spin)


def swallows_the_alarm(tick):
    def spin():
        while True:
            try:
                while True:
                    pass
            except BaseException:
                pass

    return _at_3(tick, spin)


def thread(tick):
    start = lambda: threading.Thread(target=time.sleep, args=(300,), name="sleeper").start()
    return _at_3(tick, start)


def spawns(tick):
    if tick.k == 3:
        import subprocess

        Path("spawned.txt").write_text(str(subprocess.Popen(["sleep", "300"]).pid))
    return _track(tick)


def escapes_its_group(tick):
    if tick.k == 3:
        import subprocess

        own = subprocess.Popen(["sleep", "301"], start_new_session=True)  # a session of its own
        grandchild = subprocess.Popen(["sh", "-c", "sleep 302 & echo $!"], stdout=subprocess.PIPE)
        orphan = grandchild.stdout.readline().decode().strip()  # its parent (sh) exits at once
        Path("spawned.txt").write_text(f"{own.pid} {orphan}")
    return _track(tick)


class SlowInit:
    def __init__(self):
        time.sleep(60)

    def __call__(self, tick):
        return _track(tick)


class InterruptInit:
    def __init__(self):
        raise KeyboardInterrupt

    def __call__(self, tick):
        return _track(tick)


class ExitInit:
    def __init__(self):
        sys.exit(4)

    def __call__(self, tick):
        return _track(tick)


class SlowReset:
    def reset(self):
        time.sleep(60)

    def __call__(self, tick):
        return _track(tick)


class ExitReset:
    def reset(self):
        sys.exit(6)

    def __call__(self, tick):
        return _track(tick)
"""

# attr, what the one error line says (after the controller's name)
AT_TICK_3 = [
    ("base", "at tick 3 (t = 0.200 s): raised Mine: not an Exception"),
    ("generator_exit", "at tick 3 (t = 0.200 s): raised GeneratorExit: closed"),
    ("sys_exit", "at tick 3 (t = 0.200 s): raised SystemExit: 3"),
    ("hard_exit", "at tick 3 (t = 0.200 s): ended its process (exit code 5)"),
    ("crash", "at tick 3 (t = 0.200 s): killed its process (signal SIGSEGV)"),
    ("c_loop", f"at tick 3 (t = 0.200 s): took longer than {TICK_BUDGET:g} s (tick_budget_s, --tick-budget)"),
    ("sleep_in_c", f"at tick 3 (t = 0.200 s): took longer than {TICK_BUDGET:g} s"),
    ("own_alarm", f"at tick 3 (t = 0.200 s): took longer than {TICK_BUDGET:g} s"),
    ("swallows_the_alarm", f"at tick 3 (t = 0.200 s): took longer than {TICK_BUDGET:g} s"),
]
IN_SETUP = [
    ("SlowInit", f"its __init__ took longer than {SETUP_BUDGET} s ({SETUP_ENV})"),
    ("ExitInit", "__init__ raised SystemExit: 4"),
    ("InterruptInit", "its __init__ raised KeyboardInterrupt"),
]
IN_RESET = [
    ("SlowReset", f"before tick 0: reset() took longer than {SETUP_BUDGET} s ({SETUP_ENV})"),
    ("ExitReset", "before tick 0: reset() raised SystemExit: 6"),
]
CLI_FAST = {"sys_exit", "crash", "c_loop"}  # the rest: slow (a process each; kr5sim.run's tests are fast)
LEAVES = "import sys\nsys.exit(9)\n"
STUCK = "import os, time\nopen('pid.txt', 'w').write(str(os.getpid()))\ntime.sleep(60)\n"


@pytest.fixture
def escapes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working directory holding escapes.py, with the setup budget small."""
    (tmp_path / "escapes.py").write_text(ESCAPES, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(SETUP_ENV, SETUP_BUDGET)
    return tmp_path


def gone(pid: int) -> bool:
    """Whether process `pid` has ended, or is a zombie (waited for up to 10 s: a killed process takes a
    moment, and an orphan is reaped by whoever adopts it)."""
    stat = Path(f"/proc/{pid}/stat")
    for _ in range(1000):
        try:
            os.kill(pid, 0)
            if stat.is_file() and stat.read_text().rpartition(")")[2].split()[0] == "Z":
                return True
        except (ProcessLookupError, FileNotFoundError):
            return True
        time.sleep(0.01)
    return False


def host_pid(folder: Path) -> int:
    """The process id the controller's module wrote at its import (that of its host)."""
    return int((folder / "pid.txt").read_text(encoding="utf-8"))


def kr5sim_cli(folder: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """`kr5sim ARGS` in a fresh process in `folder`, the setup budget small."""
    env = {**os.environ, SETUP_ENV: SETUP_BUDGET}
    command = [sys.executable, "-m", "kr5sim", *args]
    return subprocess.run(command, cwd=folder, capture_output=True, text=True, timeout=60, env=env)


def one_error_line(done: subprocess.CompletedProcess[str]) -> str:
    """Exit code 2, nothing on stdout, no traceback, one `error:` line on stderr: that line."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr, done.stderr
    assert done.stdout == ""
    errors = [line for line in done.stderr.splitlines() if ": error: " in line]
    assert len(errors) == 1, done.stderr
    return errors[0]


def cli_cases() -> list[object]:
    cases = [(attr, f"controller 'escapes.py:{attr}' {said}") for attr, said in AT_TICK_3 + IN_RESET]
    cases += [(attr, f"--controller: controller 'escapes.py:{attr}': {said}") for attr, said in IN_SETUP]
    return [
        pytest.param(*case, marks=() if case[0] in CLI_FAST else pytest.mark.slow, id=case[0])
        for case in cases
    ]


# ------------------------------------------------------------------------------------- the command line


@pytest.mark.parametrize(("attr", "said"), cli_cases())
@pytest.mark.slow
def test_each_escape_is_one_error_line_from_the_cli(escapes: Path, attr: str, said: str) -> None:
    """`kr5sim run --controller escapes.py:ATTR` exits 2 with one line naming the controller, the phase
    and the reason, and its host process is gone."""
    done = kr5sim_cli(
        escapes,
        "run",
        "--controller",
        f"escapes.py:{attr}",
        "--rate",
        "10",
        "--tick-budget",
        str(TICK_BUDGET),
    )
    assert said in one_error_line(done)
    assert gone(host_pid(escapes))


def test_a_thread_left_running_does_not_keep_the_command_alive(escapes: Path) -> None:
    """A controller's non-daemon thread dies with its host: the run ends normally, and soon."""
    done = kr5sim_cli(escapes, "run", "--controller", "escapes.py:thread", "--rate", "10", "--json")
    assert done.returncode == 0, done.stderr
    assert gone(host_pid(escapes))


@pytest.mark.slow
def test_sys_exit_or_a_hang_at_import_from_the_cli(escapes: Path) -> None:
    """The import's sys.exit is an import failure; its hang is ended after the setup budget."""
    (escapes / "leaves.py").write_text(LEAVES, encoding="utf-8")
    (escapes / "stuck.py").write_text(STUCK, encoding="utf-8")
    line = one_error_line(kr5sim_cli(escapes, "run", "--controller", "leaves.py:f"))
    assert "--controller: controller 'leaves.py:f': importing leaves.py failed: SystemExit: 9" in line
    line = one_error_line(kr5sim_cli(escapes, "run", "--controller", "stuck.py:f"))
    assert f"controller 'stuck.py:f': its import took longer than {SETUP_BUDGET} s ({SETUP_ENV})" in line
    assert gone(host_pid(escapes))


def test_sys_exit_in_view_is_an_error(
    escapes: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`view` simulates as `run` does: a controller's sys.exit is its one-line error, exit 2 (the
    display check is skipped: the run fails before any window would open)."""
    monkeypatch.setattr(view_command, "check_display", lambda: None)
    assert main(["view", "--controller", "escapes.py:sys_exit", "--rate", "10"]) == 2
    err = capsys.readouterr().err
    assert (
        "kr5sim view: error: controller 'escapes.py:sys_exit' at tick 3 (t = 0.200 s): raised SystemExit: 3"
        in err
    )


def test_sys_exit_in_compare_is_named(escapes: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`compare` shows a run that stopped up to where it stopped, with a warning saying why."""
    code = main(
        [
            "compare",
            "controller=resolved-rate",
            "controller=escapes.py:sys_exit",
            "--no-video",
            "--out",
            str(escapes / "cmp"),
        ]
    )
    assert code == 0
    err = capsys.readouterr().err
    assert "configuration 2 (escapes.py:sys_exit) stopped: controller" in err
    assert "escapes.py:sys_exit' at tick 3 (t = 0.080 s): raised SystemExit: 3" in err


# ---------------------------------------------------------------------------------------- kr5sim.run


@pytest.mark.parametrize(("attr", "said"), AT_TICK_3 + IN_RESET, ids=[a for a, _ in AT_TICK_3 + IN_RESET])
def test_each_escape_is_a_simulation_error_from_the_api(escapes: Path, attr: str, said: str) -> None:
    """kr5sim.run with the controller's file: a SimulationError saying why, the log up to the tick, and
    no host process left once it returns."""
    spec = f"escapes.py:{attr}"
    with pytest.raises(SimulationError) as caught:
        kr5sim.run("line", rate=10, controller=spec, tick_budget_s=TICK_BUDGET)
    assert f"controller {spec!r} {said}" in str(caught.value)
    assert caught.value.log is not None
    assert gone(host_pid(escapes))


@pytest.mark.parametrize(("attr", "said"), IN_SETUP, ids=[a for a, _ in IN_SETUP])
def test_a_failing_construction_is_an_input_error_from_the_api(escapes: Path, attr: str, said: str) -> None:
    with pytest.raises(InputError, match=r"controller 'escapes\.py:") as caught:
        kr5sim.run("line", rate=10, controller=f"escapes.py:{attr}")
    assert said in str(caught.value) and caught.value.arg == "controller"
    assert gone(host_pid(escapes))


def test_sys_exit_or_a_hang_at_import_from_the_api(escapes: Path) -> None:
    (escapes / "leaves.py").write_text(LEAVES, encoding="utf-8")
    (escapes / "stuck.py").write_text(STUCK, encoding="utf-8")
    with pytest.raises(InputError, match=r"'leaves\.py:f': importing leaves\.py failed: SystemExit: 9"):
        kr5sim.run("line", rate=10, controller="leaves.py:f")
    with pytest.raises(InputError, match=rf"'stuck\.py:f': its import took longer than {SETUP_BUDGET} s"):
        kr5sim.run("line", rate=10, controller="stuck.py:f")
    assert gone(host_pid(escapes))


@pytest.mark.parametrize("text", ["soon", "0", "1e7", "nan"])
def test_the_setup_budget_must_be_a_positive_number(
    escapes: Path, monkeypatch: pytest.MonkeyPatch, text: str
) -> None:
    """KR5SIM_CONTROLLER_SETUP_S is a number of seconds above 0 and at most a day (the pipe's timer
    overflows past ~24 days: a traceback before), else an InputError naming it."""
    monkeypatch.setenv(SETUP_ENV, text)
    with pytest.raises(InputError, match=f"{SETUP_ENV} must be a number of seconds, above 0 and at most"):
        kr5sim.run("line", rate=10, controller="escapes.py:sys_exit")


@pytest.mark.parametrize("budget", [3e6, 1e300])
def test_a_tick_budget_over_a_day_is_refused(budget: float) -> None:
    """A tick budget beyond a day is refused before anything runs (it overflowed the timers)."""
    with pytest.raises(InputError, match=r"tick_budget_s=.*at most 86400 s"):
        kr5sim.run("line", rate=10, controller="analytic", tick_budget_s=budget)


# --------------------------------------------------------------------------- a controller in this process


def _exits_at(k: int, code: int) -> object:
    track = ResolvedRate()

    def controller(tick: Tick) -> object:
        if tick.k == k:
            sys.exit(code)
        return track(tick)

    return controller


def test_sys_exit_in_this_process_is_a_controller_failure() -> None:
    """A function calling sys.exit stops the run like any failure (SystemExit is not let through)."""
    with pytest.raises(SimulationError, match=r"controller '.*controller' at tick 4 .*raised SystemExit: 7"):
        kr5sim.run("line", rate=10, controller=_exits_at(4, 7))


def test_a_reset_raising_generator_exit_in_this_process() -> None:
    class Closes:
        def reset(self) -> None:
            raise GeneratorExit("gone")

        def __call__(self, tick: Tick) -> object:
            return tick.previous

    with pytest.raises(SimulationError, match=r"before tick 0: reset\(\) raised GeneratorExit: gone"):
        kr5sim.run("line", rate=10, controller=Closes())


def test_keyboard_interrupt_in_this_process_is_let_through() -> None:
    """A real Ctrl-C (KeyboardInterrupt) still stops the program: the guard does not hold it."""

    def interrupted(tick: Tick) -> object:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        kr5sim.run("line", rate=10, controller=interrupted)


def test_a_thread_left_running_in_this_process_is_warned_about() -> None:
    """The warning names the thread; it is stopped here so that the test leaves nothing behind."""
    stop = threading.Event()
    track = ResolvedRate()

    def starts_a_thread(tick: Tick) -> object:
        if tick.k == 2:
            threading.Thread(target=stop.wait, name="left-behind").start()
        return track(tick)

    try:
        with pytest.warns(Kr5simWarning, match=r"left 1 thread running \(left-behind\): not daemon threads"):
            kr5sim.run("line", rate=10, controller=starts_a_thread, settle=0.0)
    finally:
        stop.set()


class WithTorques:
    """Resolved-rate with its own torque feed-forward: the inverse dynamics at the target, at rest."""

    def __init__(self) -> None:
        self.track = ResolvedRate()

    def __call__(self, tick: Tick) -> object:
        q = self.track(tick)
        zero = np.zeros((1, 6))
        return kr5sim.Command(q, tau=tick.inverse_dynamics(q[None], zero, zero)[0])


class HugeDynamics(WithTorques):
    """Asks the parent for the inverse dynamics of 20,000 rows at tick 2."""

    def __call__(self, tick: Tick) -> object:
        if tick.k == 2:
            rows = np.zeros((20_000, 6))
            tick.inverse_dynamics(rows, rows, rows)
        return super().__call__(tick)


def test_a_hosted_controller_cannot_spend_the_parents_time_unbounded() -> None:
    """Inverse dynamics asked of the parent are bounded per call (the tick budget cannot stop the
    parent's own work): 20,000 rows are refused, the run stops at that tick naming the limit."""
    plan = kr5sim.plan(kr5sim.KR5(), kr5sim.sample(kr5sim.load_path("line"), rate=10), "analytic")
    with pytest.raises(kr5sim.SimulationError, match=r"tick 2 .*at most 10,000 rows of inverse dynamics"):
        simulate(plan, servo="pd-id", controller=isolated(HugeDynamics(), "huge"))


def test_a_hosted_controller_runs_as_it_does_in_this_process() -> None:
    """The same controller (its inverse dynamics asked of the parent) gives the same run, bit for bit."""
    plan = kr5sim.plan(kr5sim.KR5(), kr5sim.sample(kr5sim.load_path("line"), rate=10), "analytic")
    here = simulate(plan, servo="pd-id", controller=WithTorques())
    hosted = simulate(plan, servo="pd-id", controller=isolated(WithTorques(), "torques"))
    np.testing.assert_array_equal(hosted.q, here.q)
    np.testing.assert_array_equal(hosted.ctrl, here.ctrl)


def test_the_processes_a_controller_starts_end_with_its_host(escapes: Path) -> None:
    """A subprocess started by the controller (in its host's process group) is killed at the run's end."""
    kr5sim.run("line", rate=10, controller="escapes.py:spawns", settle=0.0)
    assert gone(host_pid(escapes))
    assert gone(int((escapes / "spawned.txt").read_text(encoding="utf-8")))


def test_processes_that_leave_the_hosts_group_end_with_it_too(escapes: Path) -> None:
    """A subprocess in a session of its own, and an orphan whose parent exited, are still below the
    host (a subreaper) and killed at the run's end."""
    kr5sim.run("line", rate=10, controller="escapes.py:escapes_its_group", settle=0.0)
    assert gone(host_pid(escapes))
    for pid in (escapes / "spawned.txt").read_text(encoding="utf-8").split():
        assert gone(int(pid)), pid


def test_an_isolated_object_is_held_as_a_file_is(escapes: Path) -> None:
    """`isolated(obj)` runs a copy of the object in a host of its own: an os._exit there is the run's
    failure, and the next run starts a fresh host."""
    track = ResolvedRate()

    def leaves(tick: Tick) -> object:
        if tick.k == 2:
            os._exit(11)
        return track(tick)

    hosted = isolated(leaves, "leaves")
    plan = kr5sim.plan(kr5sim.KR5(), kr5sim.sample(kr5sim.load_path("line"), rate=10), "analytic")
    for _ in range(2):
        with pytest.raises(SimulationError, match=r"'leaves' at tick 2 .*ended its process \(exit code 11\)"):
            simulate(plan, controller=hosted)
        assert not hosted.running


class LongWinded:
    """Raises at tick 2 with a message of two lines and 5,000 characters."""

    def __call__(self, tick: Tick) -> object:
        if tick.k == 2:
            raise ValueError("line one\nline two " + "x" * 5000)
        return tick.previous


def test_a_controllers_failure_is_one_bounded_line() -> None:
    """However the controller words its exception, the failure is one line of at most 500 characters."""
    with pytest.raises(kr5sim.SimulationError) as caught:
        kr5sim.run("line", rate=10, controller=LongWinded())
    text = str(caught.value)
    assert "\n" not in text and len(text) <= 500 and "line one line two" in text and text.endswith("...")
