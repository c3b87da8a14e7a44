"""The control law: from a plan's joint targets at the control ticks to the servo input at every
physics step.

The control clock ticks at t_k = k / rate, with a last target at the path's end time. Between ticks,
at the physics rate (2 ms), the position command is

- `hold`: q_k from t_k until the next tick (a zero-order hold, as the paper's controller);
- `linear`: q_k + (t - t_k) / (t_(k+1) - t_k) (q_(k+1) - q_k), the planner running one tick ahead.

Servo modes (tau is the actuator torque, kp and kv the servo gains):

- `pd`: the plain position servo, tau = kp (q_cmd - q) - kv qdot;
- `pd-ff`: plus velocity feed-forward, tau = kp (q_cmd - q) + kv (qdot_cmd - qdot), qdot_cmd the
  planned joint velocity (q_(k+1) - q_k) rate of the current tick. It is fed through the servo's own
  input, ctrl = q_cmd + (kv / kp) qdot_cmd, so the force limits still apply;
- `pd-ff-g`: plus MuJoCo's gravity compensation through the actuators (the plant's model keeps it);
- `pd-id` (default, the best tracking on profiles that accelerate smoothly): the position servo plus
  velocity feed-forward plus the inverse-dynamics torque of the planned motion (MuJoCo's mj_inverse:
  inertia, Coriolis, gravity, joint damping) from the targets' central differences at each tick,
  interpolated between ticks like the position, fed as ctrl += tau_id / kp.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError
from kr5sim.sim.plant import Plant

Array = NDArray[np.float64]

INTERPOLATIONS = ("hold", "linear")
"""Between control ticks: hold (the target as it is) or linear (a ramp to the next)."""
TORQUE_FEED_FORWARD = ("pd-id", "cascade")  # the servo modes that feed the inverse dynamics forward


def check_interp(interp: str) -> str:
    """The interpolation if known, else InputError listing the known ones.

    Args:
        interp: an interpolation's name (`INTERPOLATIONS`)
    """
    if interp not in INTERPOLATIONS:
        raise InputError(
            f"unknown interpolation {interp!r}; choose one of {', '.join(INTERPOLATIONS)}", arg="interp"
        )
    return interp


def commands(
    plan_q: Array, ticks: Array, t: Array, interp: str, dt: float | None = None
) -> tuple[Array, Array, NDArray[np.int_]]:
    """Position command [rad], velocity command [rad/s] and tick index at physics times t (n,) [s], for
    targets plan_q (K, 6) at tick times `ticks` (K,) [s].

    With the physics step `dt` [s], each tick takes effect at the physics step nearest its time (the
    ticks are put on the physics grid: a 12 ms cycle typed as 83.333333 Hz switches on the same steps
    as 1/0.012 Hz); without it, at the first step at or after it (to 1 ns).
    """
    last = len(plan_q) - 1
    tick = tick_index(ticks, t, dt)
    nxt = np.minimum(tick + 1, last)
    span = np.where(nxt > tick, ticks[nxt] - ticks[tick], np.inf)[:, None]
    step = plan_q[nxt] - plan_q[tick]
    if interp == "linear":
        frac = np.clip((t - ticks[tick])[:, None] / span, 0.0, 1.0)
        q_cmd = plan_q[tick] + frac * step
    else:
        q_cmd = plan_q[tick].copy()
    return q_cmd, step / span, tick


def tick_index(ticks: Array, t: Array, dt: float | None = None) -> NDArray[np.int_]:
    """The tick in force at each time t (n,) [s]: the last of `ticks` (K,) [s] at or before t, each tick
    taking effect at the physics step nearest its time (dt [s]; None: at or after it, to 1 ns)."""
    early = 1e-9 if dt is None else 0.5 * dt
    found: NDArray[np.int_] = np.clip(np.searchsorted(ticks, t + early, side="right") - 1, 0, len(ticks) - 1)
    return found


TICK_BLOCK = 4096  # ticks per block of `tick_torques`


def tick_derivatives(plan_q: Array, ticks: Array) -> tuple[Array, Array]:
    """The targets' velocity [rad/s] and acceleration [rad/s^2] at each tick, (K, 6) each: central
    differences for uneven spacing, at rest before the start, and zero at the end (the end pose held)."""
    h = np.diff(ticks)
    h_prev, h_next = np.concatenate([h[:1], h]), np.concatenate([h, h[-1:]])
    padded = np.vstack([plan_q[:1], plan_q, plan_q[-1:]])
    back = (padded[1:-1] - padded[:-2]) / h_prev[:, None]
    ahead = (padded[2:] - padded[1:-1]) / h_next[:, None]
    qdot = (back * h_next[:, None] + ahead * h_prev[:, None]) / (h_prev + h_next)[:, None]
    qacc = 2.0 * (ahead - back) / (h_prev + h_next)[:, None]
    qdot[-1] = qacc[-1] = 0.0
    return qdot, qacc


def tick_torques(plant: Plant, plan_q: Array, ticks: Array) -> Array:
    """`pd-id`'s inverse-dynamics torque [N m] of the planned motion at each tick, (K, 6), worked out
    `TICK_BLOCK` ticks at a time (each block with the neighbours its differences need), so that its
    working memory does not grow with the run."""
    if len(plan_q) == 1:  # nothing moves: hold the pose against gravity
        return plant.inverse_dynamics(plan_q, np.zeros_like(plan_q), np.zeros_like(plan_q))
    out = np.empty_like(plan_q)
    for lo in range(0, len(plan_q), TICK_BLOCK):
        hi = min(lo + TICK_BLOCK, len(plan_q))
        a, b = max(lo - 1, 0), min(hi + 1, len(plan_q))
        qdot, qacc = tick_derivatives(plan_q[a:b], ticks[a:b])
        out[lo:hi] = plant.inverse_dynamics(plan_q[lo:hi], qdot[lo - a : hi - a], qacc[lo - a : hi - a])
    return out


class ControlLaw:
    """The servo inputs of a plan under a plant's servo mode, at any physics times.

    `pd-id`'s tick torques are computed once, at construction; `inputs(t)`
    then costs only interpolation, so a run asks for its inputs chunk by chunk.
    """

    def __init__(self, plant: Plant, plan_q: Array, ticks: Array, interp: str) -> None:
        self.plant, self.plan_q, self.ticks, self.interp = plant, plan_q, ticks, check_interp(interp)
        feeds = plant.servo in TORQUE_FEED_FORWARD
        self.tick_torque = tick_torques(plant, plan_q, ticks) if feeds else None

    def inputs(self, t: Array) -> tuple[Array, Array, NDArray[np.int_]]:
        """Position command [rad], servo input (ctrl) and tick index at physics times t (n,) [s]."""
        dt = self.plant.timestep
        q_cmd, qd_cmd, tick = commands(self.plan_q, self.ticks, t, self.interp, dt)
        tau = (
            None
            if self.tick_torque is None
            else commands(self.tick_torque, self.ticks, t, self.interp, dt)[0]
        )
        return q_cmd, servo_ctrl(self.plant, q_cmd, qd_cmd, tau), tick


def servo_ctrl(plant: Plant, q_cmd: Array, qd_cmd: Array, tau: Array | None) -> Array:
    """The servo input (ctrl) for position commands q_cmd [rad], velocity feed-forward qd_cmd [rad/s]
    and torque feed-forward tau [N m] (used by `pd-id` and `cascade`), rows of 6, under the plant's
    servo mode: the feed-forward goes through the position servo's input, ctrl = q_cmd + (kv / kp)
    qd_cmd + tau / kp, so the drive limits still apply."""
    if plant.servo == "pd":
        return q_cmd
    ctrl: Array = q_cmd + (plant.kv / plant.kp) * qd_cmd
    if tau is not None and plant.servo in TORQUE_FEED_FORWARD:
        ctrl = ctrl + tau / plant.kp
    return ctrl


def servo_inputs(
    plant: Plant, plan_q: Array, ticks: Array, t: Array, interp: str
) -> tuple[Array, Array, NDArray[np.int_]]:
    """Position command, servo input (ctrl) and tick at physics times t, under the plant's servo mode
    (a `ControlLaw` used once)."""
    return ControlLaw(plant, plan_q, ticks, interp).inputs(t)
