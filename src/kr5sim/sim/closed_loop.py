"""The closed-loop engine: a controller in the loop (`kr5sim.sim.controllers`), MuJoCo stepped one physics
step at a time, the controller asked at every control tick on the measured state.

Per physics step the servo input is `servo_ctrl` of the tick's command, as in a precomputed run: with
`linear` a ramp from the previous target to the new one, with `hold` the target; the `cascade` servo
adds its integrator, ki z with z' = (kp / kv) (q_cmd - q) + qdot_cmd - qdot (the velocity loop's
error; the position loop's gain is kp / kv), held within +-`WINDUP` of the drive limit. The plant's
options delay the servo input by N steps and make the measurement the controller sees (delayed,
noisy, quantised); the drives' own loops use the true state.

A controller that raises, answers NaN or the wrong shape, or takes longer than `tick_budget_s` stops
the run at that tick, naming the controller and the reason.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.kinematics import KR5
from kr5sim.planning import Plan, pose_increments
from kr5sim.sim.control import TORQUE_FEED_FORWARD, commands, servo_ctrl
from kr5sim.sim.controllers import Controller, Tick
from kr5sim.sim.guard import ControllerFailure, ask
from kr5sim.sim.plant import Plant

Array = NDArray[np.float64]

WINDUP = 0.5  # the cascade integrator's torque stays within this share of each drive limit
INTEGRAL_SHARE = 0.25  # the cascade's integrator corner: this share of its position loop's kp / kv


class ClosedLoop:
    """One run of `controller` on `plant` over the plan's clock (its targets unused but the first)."""

    def __init__(
        self,
        plant: Plant,
        controller: Controller,
        name: str,
        planned: Plan,
        interp: str,
        tick_budget_s: float,
    ) -> None:
        self.plant, self.controller, self.name, self.interp = plant, controller, name, interp
        self.budget = tick_budget_s
        self.samples = planned.samples
        self.planned_ticks = len(self.samples)
        self._clock(len(self.samples))
        self.q0, self.robot = (
            planned.q[0].copy(),
            KR5(tool=planned.tool) if planned.tool else KR5(planned.tool_offset),
        )
        self.options = plant.options
        self.rng = self.options.measurement_rng()
        self.delay = self.options.measurement_delay_steps
        self.history: deque[tuple[Array, Array]] = deque(maxlen=max(self.delay, 1))
        self.pending: deque[Array] = deque()
        self.z = np.zeros(6)
        self.ki = INTEGRAL_SHARE * plant.kp  # [N m/rad]: ki z = kv w_i z, w_i = INTEGRAL_SHARE kp / kv
        self.windup = WINDUP * plant.force_limit

    def _clock(self, count: int) -> None:
        """The plan's ticks, then more at the control rate through the settle time (`count` in all):
        the controller keeps controlling after the path's end, its desired pose the last, at rest."""
        samples, extra = self.samples, max(0, count - len(self.samples))
        assert samples.path is not None and samples.rate is not None
        after = samples.t[-1] + np.arange(1, extra + 1) / samples.rate
        self.ticks = np.concatenate([samples.t, after])
        self.desired = np.concatenate([samples.pose, np.repeat(samples.pose[-1:], extra, axis=0)])
        self.twist = np.vstack([samples.path.twists_at(samples.t), np.zeros((extra, 6))])
        self.increments = np.vstack([np.zeros((1, 6)), pose_increments(self.desired)])
        self.targets = np.full((count, 6), np.nan)
        self.qdot_ff, self.tau = np.zeros((count, 6)), np.zeros((count, 6))
        self.joint_speed = np.zeros((count, 6))  # [rad/s] J^-1 twist at each target (default torques)

    @property
    def target_error(self) -> Array:
        """(K,) the position error [m] of each target's FK against its desired pose (NaN: not asked)."""
        k = self.planned_ticks
        reached = self.robot.fk(np.nan_to_num(self.targets[:k]))[:, :3, 3]
        err: Array = np.linalg.norm(reached - self.desired[:k, :3, 3], axis=1)
        return np.where(np.isnan(self.targets[:k]).any(axis=1), np.nan, err)

    def chunks(self, nstep: int, chunk: int) -> Iterator[tuple[dict[str, NDArray[Any]], str | None]]:
        """Runs of steps: arrays t, tick, q_cmd, ctrl, q, qdot, sensors, and why the run stops (or None)."""
        plant, dt = self.plant, self.plant.timestep
        if hasattr(self.controller, "reset"):
            self.controller.reset()
        plant.reset(self.q0)
        t_all = np.arange(nstep, dtype=np.float64) * dt
        self._clock(
            len(self.samples) + max(0, math.ceil((t_all[-1] - self.samples.t[-1]) * self.samples.rate))
        )
        tick_of = np.clip(
            np.searchsorted(self.ticks, t_all + 0.5 * dt, side="right") - 1, 0, len(self.ticks) - 1
        )
        rows: list[tuple[Any, ...]] = []
        start = 0
        while start < nstep:
            i = int(tick_of[start])
            end = int(np.searchsorted(tick_of, i, side="right"))
            try:
                q_cmd, qd_cmd, tau = self._tick_commands(i, t_all[start:end])
            except ControllerFailure as exc:
                yield _stack(rows), str(exc)
                return
            logged_tick = np.minimum(tick_of[start:end], self.planned_ticks - 1)  # the plan's tick in force
            rows += self._step(t_all[start:end], logged_tick, q_cmd, qd_cmd, tau)
            start = end
            if len(rows) >= chunk or start >= nstep:
                yield _stack(rows), None
                rows = []

    def _tick_commands(self, i: int, t: Array) -> tuple[Array, Array, Array | None]:
        """Ask the controller what tick i's steps at times t need; their commands, speeds and torques."""
        last = len(self.ticks) - 1
        feeds = self.plant.servo in TORQUE_FEED_FORWARD
        if self.interp == "hold":
            self._ask(i)
            q_cmd = np.broadcast_to(self.targets[i], (len(t), 6)).copy()
            qd_cmd = np.broadcast_to(self.qdot_ff[i], (len(t), 6)).copy()
            tau = np.broadcast_to(self.tau[i], (len(t), 6)).copy() if feeds else None
            return q_cmd, qd_cmd, tau
        if i == 0:
            self._ask(0)
        pair = slice(i, min(i + 2, last + 1))
        if i < last:
            self._ask(i + 1)
        q_cmd, qd_cmd, _ = commands(self.targets[pair], self.ticks[pair], t, "linear", self.plant.timestep)
        if i < last and self._given_qdot:
            qd_cmd[:] = self.qdot_ff[i + 1]
        tau = (
            commands(self.tau[pair], self.ticks[pair], t, "linear", self.plant.timestep)[0] if feeds else None
        )
        return q_cmd, qd_cmd, tau

    def _measured(self) -> tuple[Array, Array]:
        """The state `measurement_delay_steps` ago (the start's before the run had as many), as reported."""
        if self.delay == 0 or not self.history:
            q, qdot = self.plant.data.qpos.copy(), self.plant.data.qvel.copy()
        else:
            q, qdot = self.history[-self.delay] if len(self.history) >= self.delay else self.history[0]
        measured: tuple[Array, Array] = self.options.measure(q, qdot, self.rng)
        return measured

    def _ask(self, j: int) -> None:
        """Tick j's target from the controller, checked, with its feed-forward."""
        data = self.plant.data
        now = float(data.time)
        q, qdot = self._measured()
        k_now = int(
            np.clip(np.searchsorted(self.ticks, now + 0.5 * self.plant.timestep, side="right") - 1, 0, j)
        )
        previous = self.q0 if j == 0 else self.targets[j - 1]
        dt = 0.0 if j == 0 else float(self.ticks[j] - self.ticks[j - 1])
        tick = Tick(
            j, now, float(self.ticks[j]), q, qdot, self.desired[j].copy(), self.twist[j].copy(),
            self.desired[k_now].copy(), self.increments[j].copy(), previous.copy(), dt, self.robot,
            self.plant.inverse_dynamics,
        )  # fmt: skip
        answer = ask(self.controller, tick, self.name, self.budget)
        self.targets[j] = answer.q
        self._given_qdot = answer.qdot is not None
        if answer.qdot is not None:
            self.qdot_ff[j] = answer.qdot
        elif j:
            self.qdot_ff[j] = (answer.q - previous) / dt
        if answer.tau is not None:
            self.tau[j] = answer.tau
        elif self.plant.servo in TORQUE_FEED_FORWARD:
            self.tau[j] = self._default_torque(j, answer.q)

    def _default_torque(self, j: int, q: Array) -> Array:
        """The controller's model's inverse dynamics at target j: the joint speed the desired twist asks
        for there, J(q)^-1 twist, and its change since the last target as the acceleration; the last
        target, held after the path's end, at rest."""
        if j >= self.planned_ticks - 1:
            rest = np.zeros((1, 6))
            held: Array = self.plant.inverse_dynamics(q[None], rest, rest)[0]
            return held
        speed = self.robot.solve_jacobian_one(q.tolist(), self.twist[j].tolist())
        self.joint_speed[j] = self.qdot_ff[j] if speed is None else speed  # singular: the ramp's
        qacc = (
            (self.joint_speed[j] - self.joint_speed[j - 1]) / (self.ticks[j] - self.ticks[j - 1])
            if j
            else 0 * q
        )
        torque: Array = self.plant.inverse_dynamics(q[None], self.joint_speed[j][None], qacc[None])[0]
        return torque

    def _step(
        self, t: Array, tick: NDArray[np.int_], q_cmd: Array, qd_cmd: Array, tau: Array | None
    ) -> list[tuple[Any, ...]]:
        """mj_step through one tick's steps; rows (t, tick, q_cmd, ctrl, q, qdot, sensors)."""
        plant, model, data = self.plant, self.plant.model, self.plant.data
        ctrl_all = servo_ctrl(plant, q_cmd, qd_cmd, tau)
        delay = self.options.command_delay_steps
        cascade = plant.servo == "cascade"
        out = []
        for n in range(len(t)):
            q, qdot = data.qpos.copy(), data.qvel.copy()
            self.history.append((q, qdot))
            applied = np.concatenate([ctrl_all[n], q_cmd[n], qd_cmd[n]])
            if delay:  # the drives held the first command's input before it arrived
                if not self.pending:
                    self.pending.extend([applied] * delay)
                self.pending.append(applied)
                applied = self.pending.popleft()
            ctrl = applied[:6]
            if cascade:
                self.z += plant.timestep * ((plant.kp / plant.kv) * (applied[6:12] - q) + applied[12:] - qdot)
                self.z = np.clip(self.z, -self.windup / self.ki, self.windup / self.ki)
                ctrl = ctrl + self.ki * self.z / plant.kp
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data)
            out.append((t[n], tick[n], q_cmd[n], ctrl, q, qdot, data.sensordata.copy()))
        return out


def _stack(rows: list[tuple[Any, ...]]) -> dict[str, NDArray[Any]]:
    names = ("t", "tick", "q_cmd", "ctrl", "q", "qdot", "sensors")
    if not rows:
        return {"t": np.empty(0), "tick": np.empty(0, dtype=np.int_), "q_cmd": np.empty((0, 6)),
                "ctrl": np.empty((0, 6)), "q": np.empty((0, 6)), "qdot": np.empty((0, 6)),
                "sensors": np.empty((0, 0))}  # fmt: skip
    columns = [np.array(column) for column in zip(*rows, strict=True)]
    return dict(zip(names, columns, strict=True))
