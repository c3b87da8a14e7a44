"""Controllers in the loop: at each control tick a controller sees the measured joint state and the
path's desired pose and twist, and returns the joint target (`kr5sim.sim.closed_loop` runs them).

The clock is the plan's: ticks t_k at the control rate, the last at the path's end. With `linear`
interpolation the controller, measuring at t_k, aims at the next tick's pose x(t_(k+1)) and the
command ramps from its previous target to the new one over [t_k, t_(k+1)] (one tick ahead, as a
precomputed run); before the first tick it is asked once for x(t_0). With `hold` it aims at x(t_k)
and the target is held until the next tick.

A controller is any callable `controller(tick: Tick) -> Command | (6,) array`; a `reset()` method,
if it has one, is called before each run. The built-ins (`CONTROLLERS`):

- `analytic`: the closed-form IK of x(t_target), the branch chosen by a selection criterion against
  the previous *target* (`against="command"`, default) or the measured angles (`"measured"`). The
  commanded state is the default: the IK is exact, so the measurement adds nothing to it but noise
  and lag, and a branch picked against a noisy state could differ from the planner's near a tie.
- `jacobian`: the paper's eq. 14 as it is, open loop: q_k = q_(k-1) + J(q_(k-1))^-1 dx_k, q_(k-1) the
  previous target and dx_k the desired pose increment (`kr5sim.planning.pose_increments`).
- `resolved-rate`: eq. 14 plus a gain on the measured pose error (resolved-rate control):
  q_k = q_(k-1) + J(q_(k-1))^-1 (dx_k + (1 - exp(-gain dt)) e), e = x(t_m) (-) FK(q_measured) as
  [rotation vector; position difference], x(t_m) the path's pose when the state was measured
  (`Tick.desired_measured`).
  `gain` is a rate K [1/s]: over a tick of dt = `Tick.dt` [s] the share (1 - exp(-K dt)) of the error
  is corrected, so an error decays as exp(-K t) at any control rate (against servos that follow at
  once; the arm's own lag makes it faster beyond ~5 1/s: 12 1/s for K = 10 at 10, 25 and 50 Hz alike).
  0 is `jacobian`; the default 17 1/s corrects 49 % per tick at 25 Hz (0.5 per tick before it was a
  rate), 82 % at 10 Hz, 29 % at 50 Hz. The update itself is stable for any K >= 0 (the share stays
  below 1), the loop with the arm's lag is not: gains above `RESOLVED_RATE_MAX_GAIN` are refused.
  Under `hold` the feedback also takes out part of the hold's half-tick lag, running the commands
  ahead of the path.
- `clik`: the clik planner's law from the measured state: up to `iterations` damped least-squares
  corrections from q_measured toward x(t_target) (`kr5sim.planning.clik_solve`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import real, text
from kr5sim.errors import InputError
from kr5sim.geometry import pose_error
from kr5sim.kinematics import KR5, check_criterion
from kr5sim.planning import CLIK_ITERATIONS, Plan, clik_solve
from kr5sim.sim.control import tick_derivatives

Array = NDArray[np.float64]

CONTROLLERS = ("precomputed", "analytic", "jacobian", "resolved-rate", "clik")
RESOLVED_RATE_GAIN = 17.0  # [1/s] the error's decay rate; ln 2 / 40 ms = 17.3 is 0.5 per tick at 25 Hz
# [1/s] the highest gain taken: on the realistic plant the loop rings from 120 1/s and diverges at
# 200 1/s at 100-500 Hz (the servos' own bandwidth, 2 kp / kv, is 36-172 rad/s at home)
RESOLVED_RATE_MAX_GAIN = 100.0


@dataclass(frozen=True)
class Tick:
    """What a controller sees at one control tick (SI units; poses (4, 4) of the TCP in the base frame).

    Attributes:
        k: the tick whose target is asked for.
        t: the tick's time (now) [s].
        t_measured: the time the measured state is from (t less the plant's measurement delay) [s].
        t_target: the time the target is for (the next tick's with `linear`, t itself with `hold`) [s].
        q: (6,) the measured joint angles at t_measured [rad] (noisy and quantised as the plant's
            options say).
        qdot: (6,) the measured joint speeds at t_measured [rad/s].
        desired: the desired pose at t_target (4, 4) [m].
        twist: its twist (6,) [rad/s, m/s] ([angular; linear]).
        desired_measured: the path's desired pose at t_measured (the measured error's reference) [m].
        increment: (6,) eq. 14's dx from the previous target's desired pose to `desired` [rad, m].
        previous: (6,) the previous target [rad] (the start configuration at the first tick).
        dt: t_target minus the previous target's time (0 at the first) [s].
        hold: the interpolation is `hold`.
        robot: the controller's own kinematics (the run's tool).
        inverse_dynamics: torques (n, 6) [N m] of the controller's model for q [rad], qdot [rad/s],
            qacc [rad/s^2] (n, 6).
    """

    k: int
    t: float
    t_measured: float
    t_target: float
    q: Array
    qdot: Array
    desired: Array
    twist: Array
    desired_measured: Array
    increment: Array
    previous: Array
    dt: float
    hold: bool
    robot: KR5
    inverse_dynamics: Callable[[Array, Array, Array], Array] = field(repr=False)


@dataclass(frozen=True)
class Command:
    """A controller's answer: the joint target q (6,) [rad], and optionally the velocity feed-forward
    qdot (6,) [rad/s] over the tick (default: the ramp's (q - previous) / dt with `linear`, the path's
    joint speed J(q)^-1 twist with `hold`) and the torque feed-forward tau (6,) [N m] at the target
    (default: the controller's model's inverse dynamics), used by the servo modes that feed them
    forward.

    Attributes:
        q: (6,) the joint target [rad].
        qdot: (6,) the velocity feed-forward [rad/s], or None.
        tau: (6,) the torque feed-forward [N m], or None.
    """

    q: Array
    qdot: Array | None = None
    tau: Array | None = None


class Controller(Protocol):
    """Any callable `controller(tick)` returning a `Command` or the joint target q (6,) [rad]; a
    `reset()` method, if it has one, is called before each run."""

    def __call__(self, tick: Tick) -> Command | Array:
        """The target of one control tick.

        Args:
            tick: what the controller sees at this tick
        """
        ...


class Replay:
    """The plan's own targets, ignoring the measurement: with it a closed-loop run is the precomputed
    one (same velocity and inverse-dynamics feed-forward, tick by tick).

    Args:
        planned: the plan whose targets it replays
    """

    name = "replay"

    def __init__(self, planned: Plan) -> None:
        self.q, self.t = planned.q, planned.samples.t
        self.tau: Array | None = None

    def reset(self) -> None:
        self.tau = None

    def __call__(self, tick: Tick) -> Command:
        """The target of one control tick.

        Args:
            tick: what the controller sees at this tick
        """
        if self.tau is None:
            if len(self.q) == 1:
                zero = np.zeros_like(self.q)
                self.tau = tick.inverse_dynamics(self.q, zero, zero)
            else:
                self.tau = tick.inverse_dynamics(self.q, *tick_derivatives(self.q, self.t))
        last = len(self.q) - 1
        k = min(tick.k, last)  # after the path's end: the last target, held
        qdot = None
        if tick.hold:  # the precomputed hold feeds the velocity toward the next tick forward
            span = self.t[k + 1] - self.t[k] if k < last else math.inf
            qdot = (self.q[min(k + 1, last)] - self.q[k]) / span
        return Command(self.q[k], qdot, self.tau[k])


class Analytic:
    """Online closed-form IK (see the module).

    Args:
        criterion: the branch selection criterion, one of `kr5sim.kinematics.CRITERIA`
        against: choose the branch against the previous target ("command") or the measured angles
            ("measured")
    """

    name = "analytic"

    def __init__(self, criterion: str = "first3", against: str = "command") -> None:
        self.criterion = check_criterion(criterion)
        self.against = text(against, "against", ("command", "measured"))

    def __call__(self, tick: Tick) -> Array:
        """The target of one control tick.

        Args:
            tick: what the controller sees at this tick
        """
        reference = tick.previous if self.against == "command" else tick.q
        criterion = "all" if self.criterion == "manipulability" else self.criterion
        q: Array = tick.robot.follow(tick.desired[None], reference, criterion).q[0]
        return q


class ResolvedRate:
    """Eq. 14 on the previous target plus the share (1 - exp(-gain dt)) of the measured pose error,
    `gain` a rate [1/s] (see the module).

    Args:
        gain: the measured error's decay rate [1/s]; 0: open loop
    """

    name = "resolved-rate"

    def __init__(self, gain: float = RESOLVED_RATE_GAIN) -> None:
        self.gain = real(gain, "gain")
        if not 0.0 <= self.gain <= RESOLVED_RATE_MAX_GAIN:
            raise InputError(
                f"resolved-rate gain must be 0 to {RESOLVED_RATE_MAX_GAIN:g} [1/s] (a rate: the error"
                " decays as exp(-gain t)): with the arm's own lag the loop rings above it (the realistic"
                " plant's from 120 1/s at 100-500 Hz) and diverges from 200 1/s",
                arg="gain",
                value=gain,
            )

    def __call__(self, tick: Tick) -> Array:
        """The target of one control tick.

        Args:
            tick: what the controller sees at this tick
        """
        dx = tick.increment
        if self.gain:
            error = pose_error(tick.desired_measured, tick.robot.fk(tick.q))
            dx = dx + correction_share(self.gain, tick.dt) * error
        previous = tick.previous.tolist()
        dq = tick.robot.solve_jacobian_one(previous, dx.tolist())
        if dq is None:
            raise ValueError(f"the Jacobian at the previous target {np.round(previous, 4)} rad is singular")
        target: Array = tick.previous + np.array(dq)
        return target


class Jacobian(ResolvedRate):
    """The paper's eq. 14, open loop (resolved-rate with no gain)."""

    name = "jacobian"

    def __init__(self) -> None:
        super().__init__(gain=0.0)


class Clik:
    """The clik law from the measured angles toward x(t_target), up to `iterations` corrections.

    Args:
        iterations: the most damped least-squares corrections per tick (>= 1)
    """

    name = "clik"

    def __init__(self, iterations: int = CLIK_ITERATIONS) -> None:
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
            raise InputError(
                f"clik iterations must be a whole number >= 1, got {iterations!r}", arg="iterations"
            )
        self.iterations = iterations

    def __call__(self, tick: Tick) -> Array:
        """The target of one control tick.

        Args:
            tick: what the controller sees at this tick
        """
        target = tick.desired[:3].T.tolist()  # its columns x, y, z, p
        return np.array(clik_solve(tick.robot, tick.q.tolist(), target, self.iterations))


def correction_share(rate: float, dt: float) -> float:
    """The share of an error a correction at `rate` [1/s] takes out over a tick of `dt` [s]:
    1 - exp(-rate dt), so that tick after tick the error decays as exp(-rate t) (0 for dt = 0)."""
    return -math.expm1(-rate * dt)


BUILT_IN: dict[str, Callable[..., Any]] = {
    "analytic": Analytic,
    "jacobian": Jacobian,
    "resolved-rate": ResolvedRate,
    "clik": Clik,
}
