"""Asking a controller for a tick's command, safely: its answer checked (six finite numbers, as a
`Command`), its exceptions and its overruns turned into a `ControllerFailure` that names the
controller, the tick and the reason.

A hosted controller (`kr5sim.sim.host`) is asked in its own process: nothing it does escapes. One in
this process is held as far as a process can hold its own code: any exception but KeyboardInterrupt
(a real Ctrl-C) is its failure, SystemExit and GeneratorExit included; a hang is interrupted by SIGALRM
where that is possible (see `_deadline`), which a controller hung in C code, or one that catches the
alarm, defeats (its time is then checked when it returns); `threads_left` names the threads it left."""

from __future__ import annotations

import math
import reprlib
import signal
import threading
import time
import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import one_line
from kr5sim.errors import Kr5simWarning
from kr5sim.sim.controllers import Command, Controller, Tick
from kr5sim.sim.host import SETUP_ENV, Hosted, HostFailure, setup_budget

Array = NDArray[np.float64]

TICK_BUDGET_S = 1.0  # [s] of wall time a controller may take for one tick
"""The wall time a controller may take for one tick [s]."""
FAILURE_CHARS = 500  # a controller's failure is said in one line of at most this many characters


class ControllerFailure(Exception):
    """A controller's answer (or its absence) that stops the run; the message names the controller and
    the tick. `tick` and `t` [s]: the tick asked and the simulated time then (tick None: in `reset()`,
    before tick 0, at t = 0)."""

    def __init__(self, message: str, tick: int | None = None, t: float | None = 0.0) -> None:
        self.tick, self.t = tick, t
        super().__init__(one_line(message, FAILURE_CHARS))  # however the controller's own message reads


class _Overtime(BaseException):
    pass


def reset(controller: Controller, name: str) -> None:
    """The controller's `reset()`, if it has one, before a run, within `host.setup_budget()`;
    ControllerFailure if it raises (anything but KeyboardInterrupt), takes longer or ends its host."""
    where = f"controller {name!r} before tick 0: reset()"
    if isinstance(controller, Hosted):
        try:
            controller.reset()
        except HostFailure as exc:
            raise ControllerFailure(f"{where} {exc}") from None
        return
    budget = setup_budget()
    try:
        method = getattr(controller, "reset", None)
        if not callable(method):
            return
        with _deadline(budget):
            method()
    except _Overtime:
        raise ControllerFailure(f"{where} took longer than {budget:g} s ({SETUP_ENV})") from None
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # SystemExit, GeneratorExit and its own BaseExceptions too
        raise ControllerFailure(f"{where} raised {type(exc).__name__}: {exc}") from exc


def ask(controller: Controller, tick: Tick, name: str, budget: float) -> Command:
    """The controller's answer as a checked Command, or ControllerFailure saying what went wrong."""
    where = f"controller {name!r} at tick {tick.k} (t = {tick.t:.3f} s)"
    try:
        return _ask(controller, tick, where, budget)
    except ControllerFailure as exc:
        exc.tick, exc.t = tick.k, tick.t
        raise


def _ask(controller: Controller, tick: Tick, where: str, budget: float) -> Command:
    """`ask` but the failure's tick and time."""
    tic = time.perf_counter()
    try:
        if isinstance(controller, Hosted):
            answer = controller.ask(tick, budget)
        else:
            with _deadline(budget):
                answer = controller(tick)
    except HostFailure as exc:
        raise ControllerFailure(f"{where}: {exc}") from None
    except _Overtime:
        raise ControllerFailure(
            f"{where}: took longer than {budget:g} s (tick_budget_s, --tick-budget)"
        ) from None
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # SystemExit, GeneratorExit and its own BaseExceptions too
        raise ControllerFailure(f"{where}: raised {type(exc).__name__}: {exc}") from exc
    elapsed = time.perf_counter() - tic
    if elapsed > budget:
        raise ControllerFailure(
            f"{where}: took {elapsed:.3g} s, over the {budget:g} s budget (tick_budget_s, --tick-budget)"
        )
    command = answer if isinstance(answer, Command) else Command(answer)
    return Command(
        _vector(command.q, "joint target q [rad]", where),
        None if command.qdot is None else _vector(command.qdot, "velocity feed-forward qdot [rad/s]", where),
        None if command.tau is None else _vector(command.tau, "torque feed-forward tau [N m]", where),
    )


def threads_of_the_process() -> set[threading.Thread]:
    """The non-daemon threads alive now (the reference for `threads_left`)."""
    return {t for t in threading.enumerate() if t.is_alive() and not t.daemon}


def threads_left(before: set[threading.Thread], name: str) -> None:
    """A Kr5simWarning naming the non-daemon threads started since `before` that are still alive
    (a controller's: they would keep the process alive after the run)."""
    left = sorted(t.name for t in threads_of_the_process() - before)
    if left:
        warnings.warn(
            f"controller {name!r} left {len(left)} thread{'s' if len(left) > 1 else ''} running"
            f" ({', '.join(left)}): not daemon threads, they keep the process alive after the run; stop"
            " them, make them daemons (Thread(daemon=True)) or run the controller in its own process"
            " (kr5sim.sim.host.isolated)",
            Kr5simWarning,
            stacklevel=2,
        )


def _vector(value: Any, what: str, where: str) -> Array:
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":  # not strings, objects, complex or booleans
            raise TypeError
        arr = raw.astype(np.float64)
    except KeyboardInterrupt:
        raise
    except BaseException:  # not numbers, or an object that fails to be read as any
        raise ControllerFailure(
            f"{where}: returned {reprlib.repr(value)}, not six numbers ({what})"
        ) from None
    if arr.shape != (6,):
        raise ControllerFailure(f"{where}: returned shape {arr.shape}, not (6,) ({what})")
    if not np.isfinite(arr).all():
        raise ControllerFailure(f"{where}: returned NaN or inf in its {what}: {reprlib.repr(arr.tolist())}")
    return arr


class _deadline:
    """Interrupt the block after `seconds` of wall time (SIGALRM), in the main thread and when no other
    real-time interval timer is set (a test runner's timeout, a user's watchdog: they are left alone);
    otherwise the time is only checked after the call, and a controller that hangs hangs the run."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.armed = (
            hasattr(signal, "setitimer")
            and threading.current_thread() is threading.main_thread()
            and signal.getitimer(signal.ITIMER_REAL)[0] == 0.0
        )

    def __enter__(self) -> None:
        if self.armed and math.isfinite(self.seconds):
            self.previous = signal.signal(signal.SIGALRM, self._fire)
            signal.setitimer(signal.ITIMER_REAL, self.seconds)

    def __exit__(self, *exc: object) -> None:
        if self.armed and math.isfinite(self.seconds):
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, self.previous)

    @staticmethod
    def _fire(_signum: int, _frame: object) -> None:
        raise _Overtime
