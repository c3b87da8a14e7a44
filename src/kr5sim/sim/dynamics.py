"""The arm's inverse dynamics for the planners: what the drives must give along a motion.

`inverse_dynamics(tool, payload, believed, plant)` builds the `Plant` a run would build (its tool, the
load and what the controller believes of it, the plant's mass error) and returns a callable
tau = f(q, qdot, qddot), each (n, 6) [rad, rad/s, rad/s^2] -> (n, 6) [N m]: MuJoCo's `mj_inverse` of
the controller's model (inertia with the armature, Coriolis, gravity, the joints' damping; no contacts), as a
KRC's dynamic model plans with its believed load. Gravity is in the torque whatever the servo mode:
the drive limits (`force_limit` [N m]) hold the servo and the gravity compensation together. The
planning layer takes it as a plain callable (it may not import MuJoCo).

Given the run's control `rate` [Hz] (linear interpolation, a servo with velocity feed-forward), the
torque includes the servo's answer to its command: the velocity command is the tick's secant, constant
over a tick, so at each tick it steps by qddot / rate, and the servo, which follows it within a tick
(the wrist fully, its natural frequency sqrt(kp / M) over 170 rad/s), pushes with up to kv qddot / rate
beyond the plan's own torque (50 Hz: 20 N m per rad/s^2 on A1, beside its 8.3 kg m^2 inertia at home;
0.70 on A6 beside 0.10).
It is added as an inertia, diag(kv / rate) qddot (`servo_inertia`), so toppra's torque constraint
holds it exactly.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.kinematics import Tool
from kr5sim.sim.payload import KNOWN, Payload
from kr5sim.sim.plant import DEFAULT_SERVO, Plant
from kr5sim.sim.plant_options import PlantOptions
from kr5sim.sim.plant_presets import load_plant

Array = NDArray[np.float64]


class InverseDynamics:
    """tau (n, 6) [N m] = self(q, qdot, qddot), each (n, 6) (or (6,): then (6,)), of a run's plant's
    controller model; `force_limit` (6,) [N m] the drives' limits.

    Args:
        plant: the run's plant
        servo_inertia: the servo's answer to the ticks' velocity steps, added as an inertia per joint
            (6,) [kg m^2]; None: none
    """

    def __init__(self, plant: Plant, servo_inertia: ArrayLike | None = None) -> None:
        self.force_limit: Array = plant.force_limit.copy()
        self.servo_inertia: Array = (
            np.zeros(6) if servo_inertia is None else np.asarray(servo_inertia, dtype=np.float64)
        )
        self.model = copy.copy(plant.controller)  # free motion: no contacts with the floor or obstacles
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.data = mujoco.MjData(self.model)

    def __call__(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> Array:
        """The joint torques (n, 6) [N m] (or (6,) for one state).

        Args:
            q: joint angles (n, 6) or (6,) [rad]
            qdot: joint speeds [rad/s]
            qddot: joint accelerations [rad/s^2]
        """
        arrays = [np.atleast_2d(np.asarray(x, dtype=np.float64)) for x in (q, qdot, qddot)]
        qs, vs, accs = np.broadcast_arrays(*arrays)
        out = np.empty(qs.shape)
        data = self.data
        for k in range(len(qs)):
            data.qpos[:], data.qvel[:], data.qacc[:] = qs[k], vs[k], accs[k]
            mujoco.mj_inverse(self.model, data)
            out[k] = data.qfrc_inverse
        out += self.servo_inertia * accs
        return out[0] if np.ndim(q) == 1 else out


def inverse_dynamics(
    tool: Tool | None = None,
    payload: Payload | None = None,
    believed: Payload | str | float | None = KNOWN,
    plant: PlantOptions | str | None = None,
    rate: float | None = None,
    interp: str = "linear",
    servo: str | None = None,
) -> InverseDynamics:
    """The inverse dynamics of the plant a run builds for `tool` with `payload` on the flange, the
    controller believing `believed` (as `Plant`), on the plant `plant` (a preset's name, a TOML file
    or `PlantOptions`; None: ideal): a callable tau(q, qdot, qddot) [N m] with its `force_limit`.
    With the control `rate` [Hz], `interp` and `servo` (None: the plant's, else the default), the
    servo's answer to the ticks' velocity steps too (`servo_inertia`; none for `hold` or `pd`).

    Args:
        tool: the tool; None: b6 = 0
        payload: the load on the flange; None: none
        believed: the controller's load (`KNOWN`, "none", a mass [kg] or a Payload)
        plant: a preset's name, a TOML file or `PlantOptions`; None: ideal
        rate: the control rate [Hz]; None: no servo term
        interp: the interpolation (`INTERPOLATIONS`)
        servo: the servo mode (`SERVOS`); None: the plant's, else the default
    """
    options = load_plant(plant)
    arm = Plant(tool, "pd-id", payload, believed, options)
    mode = servo or options.servo or DEFAULT_SERVO
    steps = rate is not None and interp == "linear" and mode != "pd"
    return InverseDynamics(arm, arm.kv / float(rate) if steps and rate is not None else None)


Dynamics = Callable[[Array, Array, Array], Array]

__all__ = ["Dynamics", "InverseDynamics", "inverse_dynamics"]
