"""The plant: the MuJoCo scene of the KR5 (`models/scene.xml`, the tool offset applied to the `ee`
site) with its position servos, set up for one servo mode.

Servo gains: kp from the MJCF (30000 / 3000 N m/rad on joints 1-3 / 4-6); kv critical damping at the
`home` keyframe, kv_i = 2 sqrt(kp_i M_ii(home)), M the joint-space inertia with the armature (the
MJCF's dampratio = 1 is MuJoCo's at qpos0, inside the floor with the arm stretched). Each joint's drive
limit is its `actuatorfrcrange`, on the servo plus gravity compensation together. Only
`pd-ff-g` keeps MuJoCo's gravity compensation (`gravcomp` routed through the actuators); the other
modes either leave gravity uncompensated (`pd`, `pd-ff`) or put it in the inverse-dynamics torque
(`pd-id`, `cascade`). See `kr5sim.sim.control` for the modes' laws (`cascade`'s integrator:
`kr5sim.sim.closed_loop`).

The plant's options (`PlantOptions`) make the simulated arm differ from the controller's model: the
truth gets joint friction, the controller's model (inverse dynamics, gravity compensation's share,
kv) the mass error; the payload's belief is `believed_payload`.
"""

from __future__ import annotations

import copy
import threading
from functools import lru_cache

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import instance
from kr5sim.errors import InputError
from kr5sim.kinematics import Tool, load_mjmodel, offset_tool
from kr5sim.sim.collisions import Obstacle
from kr5sim.sim.payload import KNOWN, Payload, check_belief, check_wrist_moment, compile_scene, weight_share
from kr5sim.sim.plant_options import PlantOptions, arm_bodies

Array = NDArray[np.float64]

SERVOS = ("pd", "pd-ff", "pd-ff-g", "pd-id", "cascade")
"""The servo modes: pd, pd-ff (velocity feed-forward), pd-ff-g (and MuJoCo's gravity compensation), pd-id
(inverse-dynamics feed-forward), cascade."""
DEFAULT_SERVO = "pd-id"
"""The servo mode when neither the run nor its plant names one."""
SENSORS = ("ee_pos", "ee_quat", *(f"force{i}" for i in range(1, 7)))


@lru_cache(maxsize=16)
def compiled_scene(
    tool_offset: float | tuple[float, ...],
    gravcomp: bool,
    payload: Payload | None = None,
    payload_gravcomp: float = 1.0,
    obstacles: tuple[Obstacle, ...] = (),
) -> mujoco.MjModel:
    """The compiled scene for a tool offset b6 [m] or a tool (its `frame6`'s 16 numbers, row by row),
    with or without MuJoCo's gravity compensation, with `payload` on the flange (`payload_gravcomp`:
    the share of its weight the compensation carries) and the obstacles in the world.

    Compiling takes ~20 ms, so runs share it; nothing changes the model after this.

    Args:
        tool_offset: b6 [m], or the tool's `frame6` as 16 numbers, row by row [m]
        gravcomp: with MuJoCo's gravity compensation of the arm
        payload: the load on the flange; None: none
        payload_gravcomp: the share of the payload's weight the compensation carries [-]
        obstacles: the obstacles in the world
    """
    if payload is not None or obstacles:
        frame6 = np.reshape(tool_offset, (4, 4)) if isinstance(tool_offset, tuple) else _axial(tool_offset)
        model = compile_scene(frame6, payload, payload_gravcomp, obstacles)
    elif isinstance(tool_offset, tuple):
        model = load_mjmodel(tool=np.reshape(tool_offset, (4, 4)))
    else:
        model = load_mjmodel(tool_offset=tool_offset)
    if not gravcomp:
        model.body_gravcomp[:] = 0.0
    return model


def _axial(b6: float) -> Array:
    frame6 = np.eye(4)
    frame6[2, 3] = b6
    return frame6


def check_servo(servo: str) -> str:
    """The servo mode if known, else InputError listing the known ones.

    Args:
        servo: a servo mode's name (`SERVOS`)
    """
    if servo not in SERVOS:
        raise InputError(f"unknown servo mode {servo!r}; choose one of {', '.join(SERVOS)}", arg="servo")
    return servo


def home_damping(model: mujoco.MjModel) -> Array:
    """(6,) kv [N m s/rad] that damps each servo critically at the `home` keyframe with the other joints
    held: 2 sqrt(kp_i M_ii(home)), M the joint-space inertia (armature included)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    diag, unit = np.empty(model.nv), np.zeros(model.nv)
    column = np.empty(model.nv)
    for i in range(model.nv):  # M e_i: mj_mulM's arguments are the same in every MuJoCo >= 3.3
        unit[:] = 0.0
        unit[i] = 1.0
        mujoco.mj_mulM(model, data, column, unit)
        diag[i] = column[i]
    out: Array = 2.0 * np.sqrt(model.actuator_gainprm[:, 0] * diag[model.actuator_trnid[:, 0]])
    return out


_DAMPED: dict[tuple[int, int], tuple[mujoco.MjModel, mujoco.MjModel, mujoco.MjModel]] = {}


def damped_at_home(model: mujoco.MjModel, tuned_on: mujoco.MjModel | None = None) -> mujoco.MjModel:
    """A copy of a compiled scene with kv = `home_damping` of `tuned_on` (default: the scene itself:
    the controller's model, which may carry another payload) in its servos (made once per pair)."""
    reference = model if tuned_on is None else tuned_on
    hit = _DAMPED.get((id(model), id(reference)))
    if hit is not None and hit[0] is model and hit[1] is reference:
        return hit[2]
    damped = copy.copy(model)
    damped.actuator_biasprm[:, 2] = -home_damping(reference)  # position servo: bias = -kp q - kv qdot
    if len(_DAMPED) >= 32:  # compiled_scene keeps 16 models; this keeps them alive while cached
        _DAMPED.clear()
    _DAMPED[(id(model), id(reference))] = (model, reference, damped)
    return damped


_VARIED: dict[tuple[int, PlantOptions, str], tuple[mujoco.MjModel, mujoco.MjModel]] = {}


def _varied(model: mujoco.MjModel, options: PlantOptions, which: str) -> mujoco.MjModel:
    """The compiled scene as the plant's options make it (made once per scene and options): the
    `truth` with friction, the `belief` with the mass error; `pd-ff-g`'s truth compensates the
    believed link weights (body_gravcomp scaled by the mass factors)."""
    hit = _VARIED.get((id(model), options, which))
    if hit is not None and hit[0] is model:
        return hit[1]
    if which == "belief":
        varied = options.apply_belief(model)
    else:
        varied = options.apply_truth(model)
        if which == "truth-gravcomp" and options.mass_error:
            varied = copy.copy(varied) if varied is model else varied
            varied.body_gravcomp[arm_bodies(varied)] *= options.mass_factors()
    if len(_VARIED) >= 32:
        _VARIED.clear()
    _VARIED[(id(model), options, which)] = (model, varied)
    return varied


_SCRATCH: dict[tuple[int, int], tuple[mujoco.MjModel, mujoco.MjData]] = {}


def _scratch(model: mujoco.MjModel) -> mujoco.MjData:
    """An MjData for a model's inverse dynamics, apart from any simulation's, one per model and thread
    (allocating one takes about 1 ms, a tenth of a short run)."""
    key = (id(model), threading.get_ident())
    hit = _SCRATCH.get(key)
    if hit is None or hit[0] is not model:
        if len(_SCRATCH) >= 32:
            _SCRATCH.clear()
        hit = _SCRATCH[key] = (model, mujoco.MjData(model))
    return hit[1]


class Plant:
    """The MuJoCo scene with its servos set up for one mode.

    Args:
        tool: the `Tool` whose TCP the `ee` site is; None: b6 = 0 (the wrist centre)
        servo: the servo mode (`SERVOS`)
        payload: the load the arm carries (`make_payload`); None: none
        believed_payload: the load the controller's model carries: a `Payload`, "known" (the real
            one), "none", or a mass [kg] at the real load's centre of mass
        options: how the simulated arm differs from the controller's model; None: the ideal plant
        obstacles: the obstacles compiled into the scene

    Attributes:
        model: MuJoCo's model (the true arm).
        data: MuJoCo's data.
        kp: (6,) position servo gains [N m/rad].
        kv: (6,) velocity gains [N m s/rad] (critical damping at `home`).
        force_limit: (6,) each joint's drive limit [N m] on its total actuator torque.
        sensor_pos: the slice of `sensordata` holding the `ee` site's position [m].
        sensor_quat: the slice of `sensordata` holding its quaternion.
        sensor_force: (6,) indices of the joints' actuator forces.
        tool: the `Tool` whose TCP the `ee` site is.
        payload: the load the arm carries.
        believed: the load its controller's model carries (inverse dynamics, gravity compensation, kv).
    """

    def __init__(
        self,
        tool: Tool | None = None,
        servo: str = DEFAULT_SERVO,
        payload: Payload | None = None,
        believed_payload: Payload | str | float | None = KNOWN,
        options: PlantOptions | None = None,
        obstacles: tuple[Obstacle, ...] = (),
    ) -> None:
        self.servo = check_servo(servo)
        self.options = PlantOptions() if options is None else instance(options, PlantOptions, "plant")
        # the `ee` site is its TCP (None: b6 = 0, the wrist centre)
        self.tool = offset_tool(0.0) if tool is None else instance(tool, Tool, "tool", "from kr5sim.get_tool")
        key = float(self.tool.frame6[2, 3]) if self.tool.axial else tuple(self.tool.frame6.ravel().tolist())
        self.payload = (
            None if payload is None else instance(payload, Payload, "payload", "from kr5sim.sim.make_payload")
        )
        self.believed = check_belief(believed_payload, self.payload)
        gravcomp = servo == "pd-ff-g"
        self.obstacles = tuple(obstacles)
        share = weight_share(self.payload, self.believed)
        nominal = compiled_scene(key, gravcomp, self.payload, share, self.obstacles)
        if self.payload is not None:  # the drives' limits are the scene's
            check_wrist_moment(self.payload, np.abs(nominal.jnt_actfrcrange).max(axis=1))
        belief = (
            nominal
            if self.believed == self.payload
            else compiled_scene(key, gravcomp, self.believed, 1.0, self.obstacles)
        )
        belief = _varied(belief, self.options, "belief")
        truth = _varied(nominal, self.options, "truth-gravcomp" if gravcomp else "truth")
        self.model = damped_at_home(truth, belief)
        self.data = mujoco.MjData(self.model)
        self.controller = self.model if belief is truth else belief  # its inverse dynamics
        self.kp = self.model.actuator_gainprm[:, 0].copy()
        self.kv = -self.model.actuator_biasprm[:, 2].copy()
        self.force_limit = np.abs(self.model.jnt_actfrcrange).max(axis=1)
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
        """At rest at q0 [rad] with ctrl = q0; returns the physics state vector.

        Args:
            q0: the configuration (6,) [rad]
        """
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        self.data.ctrl[:] = q0
        mujoco.mj_forward(self.model, self.data)
        state = np.empty(mujoco.mj_stateSize(self.model, self.spec))
        mujoco.mj_getState(self.model, self.data, state, self.spec)
        return state

    def inverse_dynamics(self, q: Array, qdot: Array, qacc: Array) -> Array:
        """Joint torques (n, 6) [N m] that give accelerations qacc at (q, qdot), all (n, 6): inertia,
        Coriolis, gravity and joint damping (MuJoCo's mj_inverse) of the controller's model (the believed
        payload), in its own MjData (the simulation's is untouched).

        Args:
            q: joint angles (n, 6) [rad]
            qdot: joint speeds (n, 6) [rad/s]
            qacc: joint accelerations (n, 6) [rad/s^2]
        """
        scratch = _scratch(self.controller)
        out = np.empty_like(q)
        for k in range(len(q)):
            scratch.qpos[:], scratch.qvel[:], scratch.qacc[:] = q[k], qdot[k], qacc[k]
            mujoco.mj_inverse(self.controller, scratch)
            out[k] = scratch.qfrc_inverse
        return out

    def warnings(self) -> list[str]:
        """MuJoCo warnings raised so far, as 'NAME x count'."""
        out = []
        for i in range(len(self.data.warning)):
            if self.data.warning[i].number:
                out.append(f"{mujoco.mjtWarning(i).name} x {self.data.warning[i].number}")
        return out
