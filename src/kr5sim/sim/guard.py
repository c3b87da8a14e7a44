"""Asking a controller for a tick's command, safely: its answer checked (six finite numbers, as a
`Command`), its exceptions and its overruns turned into a `ControllerFailure` that names the
controller, the tick and the reason."""

from __future__ import annotations

import math
import reprlib
import signal
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.sim.controllers import Command, Controller, Tick

Array = NDArray[np.float64]

TICK_BUDGET_S = 1.0  # [s] of wall time a controller may take for one tick


class ControllerFailure(Exception):
    """A controller's answer (or its absence) that stops the run; the message names the tick."""


class _Overtime(BaseException):
    pass


def reset(controller: Controller, name: str) -> None:
    """The controller's `reset()`, if it has one, before a run; ControllerFailure if it raises."""
    if not callable(getattr(controller, "reset", None)):
        return
    try:
        controller.reset()  # type: ignore[attr-defined]
    except Exception as exc:
        raise ControllerFailure(
            f"controller {name!r} before tick 0: reset() raised {type(exc).__name__}: {exc}"
        ) from exc


def ask(controller: Controller, tick: Tick, name: str, budget: float) -> Command:
    """The controller's answer as a checked Command, or ControllerFailure saying what went wrong."""
    where = f"controller {name!r} at tick {tick.k} (t = {tick.t:.3f} s)"
    tic = time.perf_counter()
    try:
        with _deadline(budget):
            answer = controller(tick)
    except _Overtime:
        raise ControllerFailure(
            f"{where}: took longer than {budget:g} s (tick_budget_s, --tick-budget)"
        ) from None
    except Exception as exc:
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


def _vector(value: Any, what: str, where: str) -> Array:
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":  # not strings, objects, complex or booleans
            raise TypeError
        arr = raw.astype(np.float64)
    except (TypeError, ValueError):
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
