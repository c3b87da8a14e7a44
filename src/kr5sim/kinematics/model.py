"""The KR5 Arc's facts, read from its MJCF: the one source of truth for DH table, limits, masses.

The MJCF places body link<i+1> in link<i> at pos = (a_i, 0, b_i) with quat = Rx(alpha_i), every
hinge turning about its body's z axis, and the `ee` site at (a6, 0, b6) in link6. `read_model_facts`
inverts that layout and refuses a model that does not follow it.
"""

from __future__ import annotations

import functools
import warnings
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError, Kr5simWarning, ModelError

Array = NDArray[np.float64]

LINK_BODIES = tuple(f"link{i}" for i in range(1, 7))
JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 7))
EE_SITE = "ee"
"""The MJCF site at the TCP (frame 6 at b6, or the tool's TCP)."""
WRIST_SITE = "wrist_center"
SPEED_FIELD = "max_joint_speed_deg_s"
MAX_TOOL_OFFSET = 2.0  # [m] longer than the arm's reach: no tool of a 5 kg-payload arm
_EXACT = 1e-12  # tolerance for "this MJCF number is exactly 0" [m or rad]
MUJOCO_MESSAGES: deque[str] = deque(maxlen=100)  # MuJoCo's latest warnings in this process, oldest first


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warnings (an unstable simulation, a full buffer) as a `Kr5simWarning` and in
    `MUJOCO_MESSAGES`, instead of MuJoCo's default: a raw stderr line and a MUJOCO_LOG.TXT in the
    working directory. Nothing may leave this callback (MuJoCo's C code called it)."""
    MUJOCO_MESSAGES.append(message)
    try:
        warnings.warn(f"MuJoCo: {message}", Kr5simWarning, stacklevel=2)
    except Exception:  # a filter that turns warnings into errors: the message stays in MUJOCO_MESSAGES
        pass


mujoco.set_mju_user_warning(_mujoco_warning)


def models_dir() -> Path:
    """Folder holding kr5_arc.xml and scene.xml: inside an installed wheel, else the repo's models/."""
    package = Path(__file__).resolve().parents[1]  # src/kr5sim, or kr5sim in site-packages
    for candidate in (package / "models", package.parents[1] / "models"):
        if (candidate / "kr5_arc.xml").is_file():
            return candidate
    raise ModelError(f"cannot find models/kr5_arc.xml in {package} or in the source checkout")


def robot_xml() -> Path:
    """Path of the robot-only MJCF."""
    return models_dir() / "kr5_arc.xml"


def scene_xml() -> Path:
    """Path of the scene MJCF (robot, floor, lights, camera)."""
    return models_dir() / "scene.xml"


@dataclass(frozen=True)
class ModelFacts:
    """What kr5sim knows about the arm, all SI: lengths [m], angles [rad], masses [kg].

    Attributes:
        a: (6,) DH link lengths a_i [m].
        b: (6,) DH offsets b_i along z_{i-1} [m]; b[5] is the MJCF's `ee` offset.
        alpha: (6,) DH twists alpha_i [rad].
        joint_limits: (6, 2) lower and upper joint limits [rad].
        max_speed: (6,) maximum joint speeds [rad/s].
        link_masses: (6,) masses of links 1..6 [kg].
        base_mass: the base's mass [kg].
        home: (6,) the `home` keyframe [rad].
        timestep: the physics step [s].
    """

    a: Array  # (6,) DH link lengths a_i [m]
    b: Array  # (6,) DH offsets b_i along z_{i-1} [m]; b[5] is the MJCF's `ee` offset
    alpha: Array  # (6,) DH twists alpha_i [rad]
    joint_limits: Array  # (6, 2) [rad]
    max_speed: Array  # (6,) [rad/s]
    link_masses: Array  # (6,) links 1..6 [kg]
    base_mass: float  # [kg]
    home: Array  # (6,) the `home` keyframe [rad]
    timestep: float  # physics step [s]


def load_mjmodel(
    path: Path | None = None, tool_offset: float | None = None, tool: Array | None = None
) -> mujoco.MjModel:
    """Compile an MJCF (default: the scene); `tool_offset` [m] moves the `ee` site along axis 6, or
    `tool` (4, 4), the TCP in frame 6 [m] (`Tool.frame6`), puts it at the TCP with the TCP's axes.

    Args:
        path: the MJCF file; None: the scene (models/scene.xml)
        tool_offset: b6, the `ee` site's distance along axis 6 [m]; None: the file's
        tool: the TCP in frame 6 (4, 4) [m]; wins over `tool_offset`

    Raises:
        ModelError: MuJoCo cannot load or compile the file.
    """
    try:
        model = mujoco.MjModel.from_xml_path(str(path or scene_xml()))
    except (ValueError, TypeError) as exc:  # MuJoCo's parse and compile errors
        first = " ".join(str(exc).split())[:200]
        raise ModelError(f"cannot load the MJCF {path}: {first}") from None
    site_id = model.site(EE_SITE).id
    if tool is not None:
        model.site_pos[site_id] = tool[:3, 3]
        mujoco.mju_mat2Quat(model.site_quat[site_id], np.ascontiguousarray(tool[:3, :3]).ravel())
        model.site_sameframe[site_id] = 0  # else MuJoCo keeps the site on the body frame
    elif tool_offset is not None:
        model.site_pos[site_id, 2] = check_tool_offset(tool_offset)
        model.site_sameframe[site_id] = 0
    return model


def check_tool_offset(tool_offset: float) -> float:
    """Return the tool offset b6 [m] as a float if it is finite and >= 0, else raise InputError.

    Args:
        tool_offset: b6 [m]

    Raises:
        InputError: not a number, not finite, negative or beyond the largest tool offset.
    """
    if isinstance(tool_offset, bool | str | bytes):
        raise InputError(f"must be a length [m], got {tool_offset!r}", arg="tool_offset")
    try:
        value = float(tool_offset)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"must be a length [m], got {tool_offset!r}", arg="tool_offset") from None
    if not np.isfinite(value) or not 0 <= value <= MAX_TOOL_OFFSET:
        raise InputError(
            f"the tool offset b6 must be 0 to {MAX_TOOL_OFFSET:g} m, got {tool_offset!r}", arg="tool_offset"
        )
    return value


def _x_twist(quat: Array, where: str) -> float:
    """The angle of a quaternion that must be a pure rotation about x [rad]."""
    w, x, y, z = quat
    if abs(y) > _EXACT or abs(z) > _EXACT:
        raise ModelError(f"{where}: orientation is not a rotation about x (quat {quat.tolist()})")
    return float(2.0 * np.arctan2(x, w))


def _dh_row(pos: Array, quat: Array, where: str) -> tuple[float, float, float]:
    if abs(pos[1]) > _EXACT:
        raise ModelError(f"{where}: pos y must be 0 in DH layout, got {pos.tolist()}")
    return float(pos[0]), float(pos[2]), _x_twist(quat, where)


@functools.lru_cache(maxsize=8)
def read_model_facts(path: Path | None = None) -> ModelFacts:
    """Read DH table, limits, speeds, masses and home pose from the robot MJCF (cached per path).

    Args:
        path: the robot MJCF; None: models/kr5_arc.xml

    Raises:
        ModelError: the MJCF lacks an element or does not follow the DH conventions.
    """
    model = load_mjmodel(path or robot_xml())
    try:
        bodies = [model.body(name) for name in LINK_BODIES]
        joints = [model.joint(name) for name in JOINT_NAMES]
        site = model.site(EE_SITE)
    except KeyError as exc:
        raise ModelError(f"MJCF lacks a required element: {exc}") from exc
    rows = []
    for i, (joint, body) in enumerate(zip(joints, bodies, strict=True)):
        where = f"joint{i + 1}"
        if joint.type[0] != mujoco.mjtJoint.mjJNT_HINGE or int(joint.bodyid[0]) != body.id:
            raise ModelError(f"{where} must be a hinge of body {LINK_BODIES[i]}")
        if np.abs(joint.axis - [0, 0, 1]).max() > _EXACT or np.abs(joint.pos).max() > _EXACT:
            raise ModelError(f"{where} must turn about its body's z axis through the origin")
        if i > 0:
            rows.append(_dh_row(body.pos, body.quat, f"body {LINK_BODIES[i]}"))
        elif np.abs(body.pos).max() > _EXACT or abs(_x_twist(body.quat, "link1")) > _EXACT:
            raise ModelError("body link1 must sit at the base frame's origin, unrotated")
    if int(site.bodyid[0]) != bodies[5].id:
        raise ModelError(f"site {EE_SITE!r} must belong to link6")
    rows.append(_dh_row(site.pos, site.quat, f"site {EE_SITE!r}"))
    a, b, alpha = (np.array(col) for col in zip(*rows, strict=True))

    try:
        speeds_deg = np.array(model.numeric(SPEED_FIELD).data, dtype=np.float64)
        home = np.array(model.key("home").qpos, dtype=np.float64)
    except KeyError as exc:
        raise ModelError(f"MJCF lacks {exc} (custom numeric {SPEED_FIELD!r}, keyframe 'home')") from exc
    if speeds_deg.shape != (6,):
        raise ModelError(f"{SPEED_FIELD} must hold 6 numbers, got {speeds_deg.size}")
    return ModelFacts(
        a=a,
        b=b,
        alpha=alpha,
        joint_limits=np.array([j.range for j in joints], dtype=np.float64),
        max_speed=np.deg2rad(speeds_deg),
        link_masses=np.array([float(body.mass[0]) for body in bodies]),
        base_mass=float(model.body("base").mass[0]),
        home=home,
        timestep=float(model.opt.timestep),
    )
