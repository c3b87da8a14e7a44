"""The plant: the MuJoCo scene of the KR5 (`models/scene.xml`, the tool offset applied to the `ee`
site) with its position servos, set up for one servo mode.

Servo gains come from the MJCF: kp = 30000 / 3000 N m/rad on A1-3 / A4-6, kv from dampratio 1. Only
`pd-ff-g` keeps MuJoCo's gravity compensation (`gravcomp` routed through the actuators); the other
modes either leave gravity uncompensated (`pd`, `pd-ff`) or put it in the inverse-dynamics torque
(`pd-id`). See `kr5sim.sim.control` for the modes' laws.
"""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError
from kr5sim.kinematics import load_mjmodel

Array = NDArray[np.float64]

SERVOS = ("pd", "pd-ff", "pd-ff-g", "pd-id")
DEFAULT_SERVO = "pd-id"
SENSORS = ("ee_pos", "ee_quat", *(f"force{i}" for i in range(1, 7)))


@lru_cache(maxsize=16)
def compiled_scene(tool_offset: float, gravcomp: bool) -> mujoco.MjModel:
    """The compiled scene for a tool offset b6 [m], with or without MuJoCo's gravity compensation.

    Compiling takes ~20 ms, so runs share it; nothing changes the model after this.
    """
    model = load_mjmodel(tool_offset=tool_offset)
    if not gravcomp:
        model.body_gravcomp[:] = 0.0
    return model


def check_servo(servo: str) -> str:
    """The servo mode if known, else InputError listing the known ones."""
    if servo not in SERVOS:
        raise InputError(f"unknown servo mode {servo!r}; choose one of {', '.join(SERVOS)}", arg="servo")
    return servo


class Plant:
    """The MuJoCo scene with its servos set up for one mode.

    Attributes:
        model, data: MuJoCo's model and data.
        kp, kv: (6,) servo gains [N m/rad], [N m s/rad]; force_limit: (6,) [N m].
        sensor_pos, sensor_quat: slices of `sensordata` holding the `ee` site's position and quaternion;
        sensor_force: (6,) indices of the joints' actuator forces.
    """

    def __init__(self, tool_offset: float = 0.0, servo: str = DEFAULT_SERVO) -> None:
        self.servo = check_servo(servo)
        self.model = compiled_scene(float(tool_offset), servo == "pd-ff-g")
        self.data = mujoco.MjData(self.model)
        self.kp = self.model.actuator_gainprm[:, 0].copy()
        self.kv = -self.model.actuator_biasprm[:, 2].copy()
        self.force_limit = np.abs(self.model.actuator_forcerange).max(axis=1)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        adr = [self.model.sensor(n).adr[0] for n in SENSORS]
        self.sensor_pos = slice(adr[0], adr[0] + 3)
        self.sensor_quat = slice(adr[1], adr[1] + 4)
        self.sensor_force = np.array(adr[2:])

    @property
    def timestep(self) -> float:
        """The physics step [s]."""
        return float(self.model.opt.timestep)

    def reset(self, q0: Array) -> Array:
        """At rest at q0 [rad] with ctrl = q0; returns the physics state vector."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        self.data.ctrl[:] = q0
        mujoco.mj_forward(self.model, self.data)
        state = np.empty(mujoco.mj_stateSize(self.model, self.spec))
        mujoco.mj_getState(self.model, self.data, state, self.spec)
        return state

    def inverse_dynamics(self, q: Array, qdot: Array, qacc: Array) -> Array:
        """Joint torques (n, 6) [N m] that give accelerations qacc at (q, qdot), all (n, 6): inertia,
        Coriolis, gravity and joint damping (MuJoCo's mj_inverse). Uses this plant's MjData: call
        `reset` afterwards."""
        scratch = self.data
        out = np.empty_like(q)
        for k in range(len(q)):
            scratch.qpos[:], scratch.qvel[:], scratch.qacc[:] = q[k], qdot[k], qacc[k]
            mujoco.mj_inverse(self.model, scratch)
            out[k] = scratch.qfrc_inverse
        return out

    def warnings(self) -> list[str]:
        """MuJoCo warnings raised so far, as 'NAME x count'."""
        out = []
        for i in range(len(self.data.warning)):
            if self.data.warning[i].number:
                out.append(f"{mujoco.mjtWarning(i).name} x {self.data.warning[i].number}")
        return out


Servo = Plant  # the name before 0.2, kept for scripts that use it
