"""The controller host: a user's controller in a child process of its own, asked over a pipe, so that
nothing it does takes the run with it: an exception of any kind (SystemExit and GeneratorExit too), a
sys.exit or os._exit, a crash, a hang in Python or in C code, a SIGALRM handler of its own, a thread
left running, a print.

The child is forked from the run's process; it imports the controller's file and makes the controller
(`load_in_process`, there), then answers reset() and each tick. The parent waits for each answer
within its budget: the tick budget for a tick, `setup_budget()` (`SETUP_BUDGET_S`, 10 s, or the
environment's `KR5SIM_CONTROLLER_SETUP_S` [s]) for the import and construction together and for each
reset(). A timeout kills the child; a child that dies is named by its exit code or signal; either, or
an exception raised there, is a `HostFailure` holding the reason, which the guard words with the
phase (`kr5sim.sim.guard`); a failed import or construction is an InputError, as in this process.

The child writes its stdout to stderr (C code's too), ignores Ctrl-C (the parent handles it), dies with
its parent (PR_SET_PDEATHSIG, on Linux) or when the pipe closes, and is ended at the run's end, its
threads and the processes it started (its process group) with it. A tick's inverse-dynamics calls are
answered by the parent (the plant is there).
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import math
import multiprocessing
import os
import reprlib
import signal
import sys
import time
import weakref
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any, NoReturn

import numpy as np

from kr5sim.errors import InputError
from kr5sim.processes import become_subreaper, descendants, die_with_parent
from kr5sim.sim.controllers import Command, Controller, Tick

SETUP_BUDGET_S = 10.0  # [s] a hosted controller's import and construction, and each reset()
SETUP_ENV = "KR5SIM_CONTROLLER_SETUP_S"  # the environment variable that sets it
MAX_BUDGET_S = 86_400.0  # [s] the longest budget (a day): the pipe's and the alarm's timers hold ~24 days
END_GRACE_S = 1.0  # [s] a child asked to end has this long before it is killed
MAX_DYNAMICS_ROWS = 10_000  # a hosted controller's inverse-dynamics call answered by the parent, at most

_PIPE: Connection | None = None  # in a host's child: its end of the pipe


class HostFailure(Exception):
    """Why a hosted controller gave no answer (`raised ...`, `took longer than ...`, `ended its process
    (exit code 3)`); the guard adds the controller, the tick and the phase."""


def can_host() -> bool:
    """Whether controllers can be hosted here (the platform forks)."""
    return hasattr(os, "fork")


def setup_budget() -> float:
    """[s] the wall time a hosted controller's import and construction, and a reset(), may each take."""
    text = os.environ.get(SETUP_ENV)
    if text is None:
        return SETUP_BUDGET_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 < value <= MAX_BUDGET_S:
        raise InputError(
            f"{SETUP_ENV} must be a number of seconds, above 0 and at most {MAX_BUDGET_S:g}: {text!r}"
        )
    return value


def entering(phase: str) -> None:
    """In a host's child, tell the parent its setup has reached `phase` (`__init__`); else nothing."""
    if _PIPE is not None:
        _PIPE.send(("phase", phase))


def isolated(controller: Controller, name: str | None = None) -> Hosted:
    """A controller object (or function) in a controller host of its own, for `simulate(...,
    controller=isolated(obj))`: a copy of it is made in the child at each run's start, so what it
    learns in a run stays in that run's child (its `reset()` runs there too)."""
    if not callable(controller):
        raise InputError(f"must be a callable controller, got {controller!r}", arg="controller")
    if not can_host():
        raise InputError("this platform cannot fork: run the controller in this process", arg="controller")
    label = name or getattr(controller, "name", None) or getattr(controller, "__qualname__", None)
    label = label or type(controller).__qualname__
    return Hosted(lambda: (controller, label), label)


class Hosted:
    """A controller in its controller host. The guard asks it through `ask(tick, budget)`; `reset()`
    (re)starts the child if it is not running and resets the controller there; `end()` ends the child.
    `build()` runs in the child and gives the controller (and its name)."""

    def __init__(self, build: Callable[[], tuple[Controller, str]], name: str) -> None:
        self.build, self.name = build, name
        self.pid: int | None = None
        self.pipe: Connection | None = None
        self.robot: object = None  # the tick's robot the child has
        self.phase = "import"
        self._finalizer: weakref.finalize | None = None  # type: ignore[type-arg]

    def __repr__(self) -> str:
        return f"Hosted({self.name!r}, pid={self.pid})"

    @property
    def running(self) -> bool:
        return self.pipe is not None

    def start(self) -> Hosted:
        """Fork the child and wait for its controller to be made (InputError naming the phase if that
        fails, kills its process or takes longer than `setup_budget()`)."""
        budget = setup_budget()
        self.end()
        ours, theirs = multiprocessing.Pipe()
        _flush()  # nothing buffered is written twice
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            ours.close()
            _child(theirs, self.build, parent)
        theirs.close()
        self.pid, self.pipe, self.robot, self.phase = pid, ours, None, "import"
        self._finalizer = weakref.finalize(self, _end, pid, ours, parent)
        try:
            reply = self._reply(budget, SETUP_ENV)
        except HostFailure as exc:
            where = "its __init__" if self.phase == "__init__" else "its import"
            raise InputError(f"controller {self.name!r}: {where} {exc}", arg="controller") from None
        if reply[0] == "input":
            self.end()
            if reply[1] is None:  # what its setup raised that the loader does not word (a KeyboardInterrupt)
                where = "its __init__" if self.phase == "__init__" else "its import"
                raise InputError(f"controller {self.name!r}: {where} raised {reply[3]}", arg="controller")
            raise InputError(reply[1], arg=reply[2])
        return self

    def reset(self) -> None:
        """Start the child if it is not running, then the controller's reset() there (if it has one),
        within `setup_budget()`: HostFailure if it raises, takes longer or ends its process."""
        if not self.running:
            self.start()
        reply = self._reply(setup_budget(), SETUP_ENV, request=("reset",))
        if reply[0] == "raised":
            raise HostFailure(f"raised {reply[1]}")

    def ask(self, tick: Tick, budget: float) -> Any:
        """The controller's answer to `tick` as it gave it, within `budget` [s] (HostFailure if it
        raises, takes longer or ends its process; the child is then ended)."""
        if not self.running:
            raise HostFailure("has no process (it was ended): reset() starts a new one")
        if tick.robot is not self.robot:
            self._send(("robot", tick.robot))
            self.robot = tick.robot
        fields = (
            tick.k,
            tick.t,
            tick.t_measured,
            tick.t_target,
            tick.q,
            tick.qdot,
            tick.desired,
            tick.twist,
            tick.desired_measured,
            tick.increment,
            tick.previous,
            tick.dt,
            tick.hold,
        )
        reply = self._reply(budget, "tick_budget_s, --tick-budget", ("tick", fields), tick.inverse_dynamics)
        if reply[0] == "raised":
            raise HostFailure(f"raised {reply[1]}")
        return reply[1]

    def __call__(self, tick: Tick) -> Any:
        """`ask` without a budget (a run's guard gives it the tick budget)."""
        return self.ask(tick, math.inf)

    def end(self) -> None:
        """End the child: asked to, killed after `END_GRACE_S`; nothing if it is not running."""
        if self._finalizer is not None:
            self._finalizer()
        self.pid, self.pipe, self._finalizer = None, None, None

    def _send(self, message: tuple[Any, ...]) -> None:
        assert self.pipe is not None
        try:
            self.pipe.send(message)
        except OSError:  # it is gone: the reply says how
            pass

    def _reply(
        self,
        budget: float,
        what: str,
        request: tuple[Any, ...] | None = None,
        dynamics: Callable[..., Any] | None = None,
    ) -> tuple[Any, ...]:
        """Send `request` and wait for the child's reply within `budget` [s], answering its
        inverse-dynamics calls with `dynamics` and noting its setup's phase meanwhile."""
        assert self.pipe is not None and self.pid is not None
        if request is not None:
            self._send(request)
        deadline = time.monotonic() + budget
        try:
            while True:
                left = deadline - time.monotonic() if math.isfinite(budget) else None
                if left is not None and (left <= 0 or not self.pipe.poll(left)):
                    self._kill()
                    raise HostFailure(f"took longer than {budget:g} s ({what})")
                try:
                    message = self.pipe.recv()
                except (EOFError, OSError):
                    raise HostFailure(self._death()) from None
                except Exception as exc:  # not the plain data the child sends: a broken pipe's bytes
                    self._kill()
                    raise HostFailure(f"sent what cannot be read ({type(exc).__name__}: {exc})") from None
                if message[0] == "phase":
                    self.phase = message[1]
                elif message[0] == "dynamics":
                    self._send(_dynamics(dynamics, message[1:]))
                else:
                    return tuple(message)
        except KeyboardInterrupt:  # Ctrl-C while it works: it is killed at once
            self._kill()
            raise

    def _kill(self) -> None:
        if self.pid is not None:
            _kill_all(self.pid)
        self.end()

    def _death(self) -> str:
        """How the child ended (its pipe closed): `ended its process (exit code N)` or `killed its
        process (signal NAME)`; it is reaped (killed if it lingers)."""
        assert self.pid is not None and self.pipe is not None
        pid, pipe = self.pid, self.pipe
        if self._finalizer is not None:
            self._finalizer.detach()
        self._finalizer = None
        status = _reap(pid, END_GRACE_S)
        with contextlib.suppress(OSError):
            pipe.close()
        self.pid, self.pipe = None, None
        return _status_text(status)


def _dynamics(dynamics: Callable[..., Any] | None, args: tuple[Any, ...]) -> tuple[Any, ...]:
    """The parent's answer to the child's inverse-dynamics call."""
    if dynamics is None:
        return ("raised", "RuntimeError: no inverse dynamics outside a tick")
    rows = np.shape(args[0])[0] if args and np.ndim(args[0]) == 2 else 1
    if rows > MAX_DYNAMICS_ROWS:  # the parent's time and memory, which the tick budget cannot stop
        return (
            "raised",
            f"ValueError: at most {MAX_DYNAMICS_ROWS:,} rows of inverse dynamics a call, not {rows:,}",
        )
    try:
        return ("answer", dynamics(*args))
    except Exception as exc:
        return ("raised", f"{type(exc).__name__}: {exc}")


def _status_text(status: int | None) -> str:
    if status is None:
        return "closed its pipe, so its process was killed"
    code = os.waitstatus_to_exitcode(status)
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = str(-code)
        return f"killed its process (signal {name})"
    return f"ended its process (exit code {code})"


def _reap(pid: int, grace: float) -> int | None:
    """The child's wait status once it has exited, waiting up to `grace` [s]; killed after that
    (None: it had to be killed). The processes it started (its process group) are killed too."""
    deadline = time.monotonic() + grace
    status: int | None = 0
    while True:
        try:
            done, status = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:  # reaped already (someone's SIGCHLD handler)
            break
        if done:
            break
        if time.monotonic() > deadline:
            _kill_all(pid)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
            status = None
            break
        time.sleep(0.002)
    _kill_all(pid)  # what it left running in its group
    return status


def _kill_all(pid: int) -> None:
    """SIGKILL to the child, its process group and every process below it (also one that started a
    session of its own), found before any is killed."""
    below = descendants(pid)
    for kill in (os.kill, os.killpg):
        with contextlib.suppress(OSError):
            kill(pid, signal.SIGKILL)
    for other in below:
        with contextlib.suppress(OSError):
            os.kill(other, signal.SIGKILL)


def _end(pid: int, pipe: Connection, owner: int) -> None:
    """End a child (the finalizer of its `Hosted`, also at exit): ask it to exit, then reap it."""
    if os.getpid() != owner:  # a fork of the parent: the child is not this process's to end
        return
    with contextlib.suppress(OSError, ValueError):
        pipe.send(("end",))
    with contextlib.suppress(OSError):
        pipe.close()
    _reap(pid, END_GRACE_S)


# ------------------------------------------------------------------------------------------- the child


def _child(pipe: Connection, build: Callable[[], tuple[Controller, str]], parent: int) -> NoReturn:
    """The host's process: set up, make the controller, answer until asked to end; never returns."""
    code = 0
    try:
        _detach(parent)
        made = _made(pipe, build)
        if made is not None:
            pipe.send(("ready", made[1]))
            _serve(pipe, made[0])
    except BaseException:  # the pipe broke: the parent is gone or ended it
        code = 70
    for below in descendants(os.getpid()):  # what the controller started, its own sessions too
        with contextlib.suppress(OSError):
            os.kill(below, signal.SIGKILL)
    _exit(code)


def _made(pipe: Connection, build: Callable[[], tuple[Controller, str]]) -> tuple[Controller, str] | None:
    """The controller, made (its import's and construction's phases told); None if that failed,
    after telling the parent why."""
    global _PIPE
    _PIPE = pipe
    try:
        return build()
    except InputError as exc:
        pipe.send(("input", exc.message, exc.arg))
    except BaseException as exc:  # a KeyboardInterrupt it raised itself
        pipe.send(("input", None, "controller", _described(exc)))  # the parent words it with the phase
    finally:
        _PIPE = None
    return None


def _exit(code: int) -> NoReturn:
    _flush()
    os._exit(code)


def _flush() -> None:
    """Python's and C's buffered standard streams written out."""
    for stream in (sys.stdout, sys.__stderr__):
        with contextlib.suppress(Exception):
            stream.flush()  # type: ignore[union-attr]
    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)


def _detach(parent: int) -> None:
    """The child's process set up: its own process group, Ctrl-C ignored (the parent's), the kr5sim
    command's signal handlers back to the defaults, killed when the parent dies, stdout sent to stderr."""
    gc.freeze()  # the parent's objects: not the child's collector's to walk (nor copy, page by page)
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)  # a process group of its own: what it starts is ended with it
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT, signal.SIGALRM):
        signal.signal(sig, signal.SIG_DFL)
    become_subreaper()  # orphans below it stay found (`descendants`)
    if not die_with_parent(parent):  # the parent died before it was armed
        os._exit(0)
    with contextlib.suppress(OSError):
        os.dup2(2, 1)
    with contextlib.suppress(Exception):  # each line written as it is printed
        sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]


def _serve(pipe: Connection, controller: Controller) -> None:
    """Answer the parent's requests (robot, reset, tick) until it asks to end or goes."""
    robot: Any = None
    while True:
        request = pipe.recv()
        if request[0] == "end":
            return
        if request[0] == "robot":
            robot = request[1]
            continue
        try:
            if request[0] == "reset":
                method = getattr(controller, "reset", None)
                answer = method() if callable(method) else None
                answer = None  # what reset() returns is not asked for
            else:
                k, t, t_measured, t_target, q, qdot, desired, twist, then, dx, previous, dt, hold = request[1]
                tick = Tick(
                    k,
                    t,
                    t_measured,
                    t_target,
                    q,
                    qdot,
                    desired,
                    twist,
                    then,
                    dx,
                    previous,
                    dt,
                    hold,
                    robot,
                    _Dynamics(pipe),
                )
                answer = controller(tick)
        except BaseException as exc:  # anything it raises is its failure
            pipe.send(("raised", _described(exc)))
            continue
        pipe.send(("answer", _plain(answer)))


def _plain(answer: Any) -> Any:
    """The answer as data the parent reads without running the controller's code: a Command of its
    parts, each as given if it is made of numbers, text, lists and arrays, else as an array of them,
    else its repr."""
    if isinstance(answer, Command):
        return Command(*(_plain_part(part) for part in (answer.q, answer.qdot, answer.tau)))
    return _plain_part(answer)


def _plain_part(value: Any) -> Any:
    try:
        if _is_plain(value):
            return value
        arr = np.asarray(value)
        if type(arr) is np.ndarray and not arr.dtype.hasobject:
            return arr
        return reprlib.repr(value)
    except BaseException:  # its own conversions failed
        return _described_repr(value)


def _is_plain(value: Any, depth: int = 0) -> bool:
    if type(value) is np.ndarray:
        return not value.dtype.hasobject
    if type(value) in (list, tuple):
        return depth < 3 and all(_is_plain(v, depth + 1) for v in value)
    return type(value) in (type(None), bool, int, float, complex, str, bytes) or (
        type(value).__module__ == "numpy" and isinstance(value, np.generic)
    )


def _described_repr(value: Any) -> str:
    try:
        return reprlib.repr(value)
    except BaseException:  # its __repr__ failed
        return f"a {type(value).__name__}"


class _Dynamics:
    """A tick's inverse dynamics in the child: asked of the parent, which has the plant."""

    def __init__(self, pipe: Connection) -> None:
        self.pipe = pipe

    def __call__(self, q: Any, qdot: Any, qacc: Any) -> Any:
        self.pipe.send(("dynamics", *(_plain_part(x) for x in (q, qdot, qacc))))
        reply = self.pipe.recv()
        if reply[0] == "raised":
            raise ValueError(reply[1])
        return reply[1]


def _described(exc: BaseException) -> str:
    try:
        return f"{type(exc).__name__}: {exc}"
    except BaseException:  # its __str__ failed
        return type(exc).__name__
