"""The two engines of a run, each a source of chunks of physics steps: the precomputed plan through
MuJoCo's C rollout (the fast path), or a controller in the loop (`kr5sim.sim.closed_loop`), which also
runs a precomputed plan on the `cascade` servo (its integrator needs the state at every step).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from mujoco import rollout
from numpy.typing import NDArray

from kr5sim.checks import real
from kr5sim.errors import InputError
from kr5sim.planning import Plan
from kr5sim.sim.closed_loop import ClosedLoop
from kr5sim.sim.collisions import obstacles_of
from kr5sim.sim.control import ControlLaw
from kr5sim.sim.controller_loading import CONTROLLERS, load_controller
from kr5sim.sim.controllers import Controller, Replay
from kr5sim.sim.host import MAX_BUDGET_S
from kr5sim.sim.monitor import Stop
from kr5sim.sim.plant import Plant

Array = NDArray[np.float64]
Chunks = Iterator[tuple[dict[str, NDArray[Any]], Stop | None]]  # runs of steps, and why the run stops there


def engine(
    plant: Plant,
    planned: Plan,
    interp: str,
    controller: str | Controller | None,
    options: dict[str, Any] | None,
    budget_s: float,
) -> tuple[str, dict[str, Any], Callable[[int, float], Chunks], Array]:
    """The controller's name and options, its run's chunks (a function of the step count and the
    chunks' length [s]) and its targets' position error per tick [m] (filled as the run goes). The
    `analytic` controller takes the plan's criterion unless its options name one. `budget_s` [s] holds
    a user's controller only: a built-in one is kr5sim's own code, and a loaded machine must not stop it."""
    if real(budget_s, "tick_budget_s", positive=True) > MAX_BUDGET_S:
        raise InputError(f"at most {MAX_BUDGET_S:g} s (a day) per tick", arg="tick_budget_s", value=budget_s)
    if controller is None or controller == "precomputed":
        if options:
            raise InputError("the precomputed controller takes no options", arg="controller_options")
        if plant.servo != "cascade":  # the fast path: MuJoCo's C rollout of the whole plan
            law = ControlLaw(plant, planned.q, planned.samples.t, interp)

            def rolled(nstep: int, seconds: float) -> Chunks:
                return _precomputed(plant, law, planned.q[0], nstep, seconds)

            return "precomputed", {}, rolled, planned.pos_error
        controller, name, budget_s = Replay(planned), "precomputed", math.inf  # kr5sim's own: no budget
    else:
        options = dict(options or {})
        if controller == "analytic" and planned.criterion and "criterion" not in options:
            options["criterion"] = planned.criterion
        extra: dict[str, Any] = {}  # what a built-in takes from the plan, not one of the run's options
        if controller == "mink" and "obstacles" not in options:
            extra["obstacles"] = obstacles_of(planned.samples.path)  # kept away from as constraints
        builtin = isinstance(controller, str) and controller in CONTROLLERS
        controller, name = load_controller(controller, **options, **extra)
        budget_s = math.inf if builtin else budget_s
    loop = ClosedLoop(plant, controller, name, planned, interp, budget_s)
    target_error = np.full(len(planned.samples), np.nan)

    def chunks(nstep: int, seconds: float) -> Chunks:
        for columns, stop in loop.chunks(nstep, max(1, round(seconds / plant.timestep))):
            target_error[:] = loop.target_error
            yield columns, stop

    return name, dict(options or {}), chunks, target_error


def _precomputed(plant: Plant, law: ControlLaw, q0: Array, nstep: int, seconds: float) -> Chunks:
    """The plan's inputs through MuJoCo's C rollout, `seconds` at a time (the servo input delayed by
    the plant's `command_delay_steps`, the drives holding the first input before)."""
    dt, delay = plant.timestep, plant.options.command_delay_steps
    chunk = max(1, round(seconds / dt))
    state = plant.reset(q0)
    held: Array | None = None
    for start in range(0, nstep, chunk):
        t: Array = np.arange(start, min(start + chunk, nstep), dtype=np.float64) * dt
        q_cmd, ctrl, tick = law.inputs(t)
        if delay:
            held = np.repeat(ctrl[:1], delay, axis=0) if held is None else held
            ctrl, held = np.vstack([held, ctrl])[: len(t)], np.vstack([held, ctrl])[len(t) :][-delay:]
        qpos, qvel = np.empty((len(t), 6)), np.empty((len(t), 6))
        qpos[0], qvel[0] = state[1:7], state[7:13]
        states, sens = rollout.rollout(plant.model, plant.data, state, ctrl[None])
        qpos[1:], qvel[1:] = states[0, :-1, 1:7], states[0, :-1, 7:13]
        state = states[0, -1]
        yield (
            {"t": t, "tick": tick, "q_cmd": q_cmd, "ctrl": ctrl, "q": qpos, "qdot": qvel, "sensors": sens[0]},
            None,
        )
