"""Typed simulation failures: each way a run stops raises its own SimulationError subclass, carrying the
simulated time and tick it stopped at, its data and the log, with the message it always had; the
sweep's status comes from the type."""

from __future__ import annotations

import re
import warnings
from typing import Any

import numpy as np
import pytest

import kr5sim
from kr5sim import KR5, run, simulate
from kr5sim.app.sweep.execute import status_of
from kr5sim.errors import (
    CollisionError,
    ContactError,
    ControllerError,
    DivergedError,
    InfeasibleError,
    PlanningError,
    SimulationError,
)
from kr5sim.planning import parse_task, plan, sample
from kr5sim.sim import ResolvedRate, Tick

STATUSES = {
    SimulationError: "error",
    DivergedError: "diverged",
    InfeasibleError: "infeasible",
    ContactError: "collision",
    ControllerError: "controller",
}


def stopped_at(exc: SimulationError) -> None:
    """The run's log ends at the step the error names; the summary's `stopped` is its message."""
    log = exc.log
    assert log is not None and len(log.t) > 0
    assert exc.t == pytest.approx(float(log.t[-1])) and exc.tick == int(log.tick[-1])
    assert log.summary["stopped"] == str(exc)
    assert f"t = {exc.t:.3f} s" in str(exc)


def test_too_fast_a_path_is_an_infeasible_error_naming_the_joint() -> None:
    """The circle at 4 m/s: an InfeasibleError whose joint and ratio are the message's."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", kr5sim.Kr5simWarning)  # the plan's too-fast steps
        with pytest.raises(InfeasibleError) as caught:
            run("circle", speed=4.0, accel=5.0, rate=50)
    exc = caught.value
    stopped_at(exc)
    found = re.match(
        r"infeasible: joint (\d) moves at \d+ deg/s at t = [\d.]+ s, ([\d.]+)x the KR5's", str(exc)
    )
    assert found is not None and str(exc).endswith(
        "; slow the path down (a lower speed or a longer duration)"
    )
    assert exc.joint == int(found[1]) and f"{exc.ratio:.2f}" == found[2] and exc.ratio is not None
    assert exc.ratio > kr5sim.sim.SPEED_TOLERANCE
    qdot = np.abs(exc.log.qdot[-1]) / KR5().max_speed
    assert int(np.argmax(qdot)) + 1 == exc.joint and qdot.max() == pytest.approx(exc.ratio)


def test_a_tiny_error_bound_is_a_diverged_error_with_the_error() -> None:
    """max_error_mm=0.05: a DivergedError at the first step past it, its error_mm the log's last."""
    with pytest.raises(DivergedError) as caught:
        run(rate=25, max_error_mm=0.05)
    exc = caught.value
    stopped_at(exc)
    assert str(exc) == (
        f"diverged: the end-effector is {exc.error_mm:.1f} mm off the path at t = {exc.t:.3f} s"
        " (limit 0.05 mm)"
    )
    assert exc.error_mm is not None and exc.error_mm > 0.05
    assert exc.error_mm == pytest.approx(float(exc.log.pos_err_mm[-1]))
    assert (exc.log.pos_err_mm[:-1] <= 0.05).all()


TRACK = ResolvedRate()


def _line_plan() -> kr5sim.Plan:
    return plan(KR5(), sample(kr5sim.load_path("line"), rate=10), "analytic")


def mine(tick: Tick) -> Any:
    """Resolved-rate control that raises at tick 5."""
    if tick.k == 5:
        raise RuntimeError("boom")
    return TRACK(tick)


def test_a_raising_controller_is_a_controller_error_at_its_tick() -> None:
    """A controller raising at tick 5: a ControllerError naming it, at tick 5 and the time it was asked."""
    with pytest.raises(ControllerError) as caught:
        simulate(_line_plan(), controller=mine)
    exc = caught.value
    assert exc.controller == "mine" and exc.tick == 5 and exc.t is not None
    assert str(exc) == f"controller 'mine' at tick 5 (t = {exc.t:.3f} s): raised RuntimeError: boom"
    assert exc.log is not None and exc.log.summary["stopped"] == str(exc)
    assert 0.4 < exc.t < 0.5 + 1e-9 and exc.log.t[-1] < exc.t  # tick 5's target asked at tick 4, linear


def test_a_failing_reset_is_a_controller_error_before_the_first_tick() -> None:
    """A controller whose reset() raises: a ControllerError at t = 0 with no tick, and an empty log."""

    class Broken:
        name = "broken"

        def reset(self) -> None:
            raise OSError("no hardware")

        def __call__(self, tick: Tick) -> Any:
            return tick.previous

    with pytest.raises(ControllerError) as caught:
        simulate(_line_plan(), controller=Broken())
    exc = caught.value
    assert (exc.controller, exc.t, exc.tick) == ("broken", 0.0, None)
    assert str(exc) == "controller 'broken' before tick 0: reset() raised OSError: no hardware"
    assert exc.log is not None and len(exc.log.t) == 0


@pytest.mark.filterwarnings("ignore::kr5sim.errors.Kr5simWarning")  # the descent's last steps are fast
def test_a_contact_in_the_simulation_is_a_contact_error_with_the_pair() -> None:
    """A descent into the floor: a ContactError (not the plan's CollisionError) with the pair, depth and
    force of the message and of the log's last step."""
    task = {
        "start": [0.9, 0, 0.6, 0, 180, 0],
        "speed": 0.1,
        "accel": 1.0,
        "moves": [{"type": "line", "to": [0.9, 0, 0.02, 0, 180, 0]}],
    }
    with pytest.raises(ContactError) as caught:
        simulate(plan(KR5(), sample(parse_task(task), rate=25.0), "analytic", "first3"))
    exc = caught.value
    assert not isinstance(exc, CollisionError | PlanningError)
    stopped_at(exc)
    assert exc.pair is not None and exc.depth_mm is not None and exc.force_n is not None
    a, b = exc.pair.split("/")
    assert b == "floor" and str(exc) == (
        f"collision: {a} hits {b} at t = {exc.t:.3f} s, depth {exc.depth_mm:.1f} mm,"
        f" force {exc.force_n:.0f} N"
    )
    assert exc.depth_mm == exc.log.contact_depth_mm[-1] and exc.force_n == exc.log.contact_force_n[-1]


@pytest.mark.parametrize("kind", list(STATUSES))
def test_the_sweep_status_comes_from_the_type_not_the_words(kind: type[SimulationError]) -> None:
    """Each kind's status, whatever its message says (a subclass with other words, or another kind's)."""

    class Reworded(kind):  # type: ignore[misc, valid-type]
        def __init__(self) -> None:
            super().__init__("infeasible: words of another kind", t=1.0, tick=2)

    assert kind.status == STATUSES[kind]
    assert status_of(kind("diverged: the words say so")) == STATUSES[kind]
    assert status_of(Reworded()) == STATUSES[kind]
    assert (Reworded().t, Reworded().tick) == (1.0, 2)


def test_the_typed_failures_are_exported() -> None:
    """The four kinds are SimulationErrors, exported from kr5sim and kr5sim.errors alike."""
    for name in ("DivergedError", "InfeasibleError", "ContactError", "ControllerError"):
        assert getattr(kr5sim, name) is getattr(kr5sim.errors, name) and name in kr5sim.__all__
        assert issubclass(getattr(kr5sim, name), SimulationError)
    assert issubclass(CollisionError, PlanningError) and not issubclass(CollisionError, SimulationError)


def test_a_controller_that_fails_its_own_setup_is_a_controller_row() -> None:
    """At run time an InputError about the controller is its own import or __init__ failing (the
    spec's file and class were checked when it loaded): the row's status is `controller`; other
    InputErrors stay `input`."""
    from kr5sim.app.sweep.execute import status_of

    assert (
        status_of(kr5sim.InputError("its __init__ raised RuntimeError: boom", arg="controller"))
        == "controller"
    )
    assert status_of(kr5sim.InputError("must be > 0", arg="rate")) == "input"
