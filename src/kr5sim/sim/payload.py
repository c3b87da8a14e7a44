"""Payloads on the flange (KUKA LOAD_DATA): what the simulated arm carries and what its controller
believes it carries.

A payload is a rigid body fixed to link 6: its mass [kg], its centre of mass in KUKA's flange frame
[m] (z out of the flange, as LOAD_DATA's CM: `CM {X 100}` is 100 mm sideways, `CM {Z 100}` 100 mm out;
`kr5sim.kinematics.FLANGE_IN_FRAME6`) and its principal moments of inertia about that point along the
flange axes [kg m^2] (LOAD_DATA's J with CM's A, B, C = 0). The
plant's MuJoCo model carries the real payload; the controller's model (the inverse dynamics of
`pd-id`, the gravity compensation of `pd-ff-g`) carries the believed one: the same (known), none
(unknown) or another (wrong).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from numbers import Real
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import one_line, real
from kr5sim.errors import InputError, ModelError
from kr5sim.geometry import as_array
from kr5sim.kinematics import EE_SITE, FLANGE_IN_FRAME6, load_mjmodel, scene_xml
from kr5sim.planning import MAX_ACCEL
from kr5sim.sim.collisions import Obstacle, add_obstacles

Array = NDArray[np.float64]

RATED_KG = 5.0  # the KR5 arc's rated payload (KUKA's data sheet)
"""The KR5 arc's rated payload [kg] (KUKA's data sheet)."""
KNOWN = "known"  # the controller believes the real payload
"""`believed_payload`: the controller believes the real payload."""
NONE = "none"  # the controller believes there is no payload (None's name in files and on the command line)
"""`believed_payload`: the controller believes there is no payload (None's name in files and on the command
line)."""
PAYLOAD_BODY = "payload"
_SPHERE_RADIUS = 0.05  # [m] the default inertia: a solid sphere of this radius


@dataclass(frozen=True)
class Payload:
    """A load fixed to the flange: mass [kg], centre of mass in KUKA's flange frame (z out of the
    flange) (3,) [m], principal moments of inertia about it along the flange axes (3,) [kg m^2].

    Attributes:
        mass: the mass [kg].
        com: the centre of mass in the flange frame (3,) [m].
        inertia: the principal moments of inertia along the flange axes (3,) [kg m^2].
        name: shown in summaries.
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]
    name: str = "payload"

    def summary(self) -> dict[str, Any]:
        """JSON-ready, in KUKA's units: mass_kg, com_mm, inertia_kg_m2, name."""
        return {
            "name": self.name,
            "mass_kg": self.mass,
            "com_mm": [1e3 * c for c in self.com],
            "inertia_kg_m2": list(self.inertia),
        }


def make_payload(
    mass_kg: float,
    com_mm: ArrayLike = (0.0, 0.0, 0.0),
    inertia_kg_m2: ArrayLike | None = None,
    name: str = "payload",
) -> Payload:
    """A `Payload` from LOAD_DATA's numbers: M [kg], the centre of mass X, Y, Z [mm] in KUKA's flange
    frame (Z out of the flange) and JX, JY, JZ [kg m^2] along its axes (default: a solid 50 mm-radius
    sphere of that mass).

    Args:
        mass_kg: the mass M [kg], > 0 and at most the rated load
        com_mm: the centre of mass X, Y, Z in the flange frame (3,) [mm]
        inertia_kg_m2: JX, JY, JZ (3,) [kg m^2]; None: a solid sphere of 50 mm radius
        name: shown in summaries

    Raises:
        InputError: a mass out of range, a centre of mass beyond 1 m, or moments that are no body's.
    """
    mass = real(mass_kg, "mass_kg", positive=True)
    if mass > RATED_KG:
        raise InputError(
            f"{mass:g} kg is over the KR5 arc's rated payload of {RATED_KG:g} kg: the arm is not rated to"
            " carry it",
            arg="mass_kg",
        )
    com = as_array(com_mm, (3,), "payload centre of mass [mm]")
    if com.ndim != 1 or np.linalg.norm(com) > 1000.0:
        raise InputError(
            f"the centre of mass must be one point within 1000 mm of the flange, got {com.tolist()}",
            arg="com_mm",
        )
    if inertia_kg_m2 is None:
        inertia = np.full(3, 0.4 * mass * _SPHERE_RADIUS**2)
    else:
        inertia = as_array(inertia_kg_m2, (3,), "payload inertia [kg m^2]")
    if inertia.ndim != 1 or (inertia < 0).any() or (2.0 * inertia.max() > inertia.sum() + 1e-12):
        raise InputError(
            f"principal moments of inertia must be >= 0, each at most the sum of the other two, got"
            f" {inertia.tolist()}",
            arg="inertia_kg_m2",
        )
    c = tuple(float(x) / 1e3 for x in com)
    j = tuple(float(x) for x in inertia)
    return Payload(mass, (c[0], c[1], c[2]), (j[0], j[1], j[2]), str(name))


def compile_scene(
    tool_frame6: Array | None,
    payload: Payload | None,
    gravcomp: float = 1.0,
    obstacles: tuple[Obstacle, ...] = (),
) -> mujoco.MjModel:
    """The scene with the `ee` site at the TCP (`Tool.frame6`, None: frame 6 itself), `payload` fixed
    to link 6 (`gravcomp`: the share of its weight MuJoCo's gravity compensation carries) and the
    obstacles in the world."""
    spec = mujoco.MjSpec.from_file(str(scene_xml()))
    add_obstacles(spec, obstacles)
    if tool_frame6 is not None:
        site = spec.site(EE_SITE)
        site.pos = tool_frame6[:3, 3].tolist()
        site.quat = _quat(tool_frame6[:3, :3]).tolist()
    if payload is not None:
        at = FLANGE_IN_FRAME6[:3, 3] + FLANGE_IN_FRAME6[:3, :3] @ np.array(payload.com)
        spec.body("link6").add_body(
            name=PAYLOAD_BODY,
            pos=at.tolist(),
            quat=_quat(FLANGE_IN_FRAME6[:3, :3]).tolist(),
            mass=payload.mass,
            ipos=[0.0, 0.0, 0.0],
            inertia=list(payload.inertia),
            explicitinertial=True,
            gravcomp=float(gravcomp),
        )
    try:
        return spec.compile()
    except ValueError as exc:  # MuJoCo's compile errors
        raise ModelError(
            f"cannot compile the scene with {payload}: {' '.join(str(exc).split())[:200]}"
        ) from None


def _quat(rot: Array) -> Array:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=np.float64).ravel())
    return quat


GRAVITY = 9.81  # [m/s^2]
WRIST_JOINTS = ("joint4", "joint5", "joint6")
WRIST_LINKS = ("link4", "link5", "link6")  # joint 4 turns all three, joint 5 links 5-6, joint 6 link 6
# [rad/s^2] KUKA's worst-case A4-A6 accelerations for a same-class arc robot (KR 8 R1440-2 arc HW, KUKA's
# ROS 2 descriptions: kroshu/kuka_robot_descriptions, kuka_cybertech_support/config/
# kr8_r1440_2_arc_hw_joint_limits.yaml)
KUKA_CLASS_WRIST_ACCEL = (47.7, 49.0, 215.0)
# [rad/s^2] the dynamic check's reference accelerations of joints 4-6: the PTP limits (planning.MAX_ACCEL),
# capped at what KUKA rates a same-class wrist for: 47.7, 49.0, 58.4
REFERENCE_ACCEL = tuple(min(float(a), b) for a, b in zip(MAX_ACCEL[3:], KUKA_CLASS_WRIST_ACCEL, strict=True))
_GRID_Q5 = 37  # wrist poses sampled over joint 5's range (and 0, +-90 deg)
_GRID_Q6 = 36  # and over a turn of joint 6


@dataclass(frozen=True)
class _WristPoses:
    """Links 4-6 of the MJCF over a grid of wrist poses (q5, q6), in the world frame of a fixed arm:
    each joint's anchor and axis (n, 3, 3) [m], each link's mass (3,) [kg], centre of mass (n, 3, 3)
    [m], principal axes (n, 3, 3, 3) and moments (3, 3) [kg m^2], link 6's frame (n, 3) [m], (n, 3, 3)."""

    anchor: Array
    axis: Array
    mass: Array
    com: Array
    rot: Array
    moments: Array
    frame6_pos: Array
    frame6_rot: Array


@functools.lru_cache(maxsize=1)
def _wrist_poses() -> _WristPoses:
    """The wrist's own links read from the robot's compiled model, posed over the grid."""
    model = load_mjmodel(scene_xml())
    data = mujoco.MjData(model)
    joints = [model.joint(name) for name in WRIST_JOINTS]
    bodies = [model.body(name).id for name in WRIST_LINKS]
    low, high = joints[1].range
    q5 = np.unique(np.concatenate([np.linspace(low, high, _GRID_Q5), [0.0, -np.pi / 2, np.pi / 2]]))
    q6 = np.linspace(-np.pi, np.pi, _GRID_Q6, endpoint=False)
    rows: list[list[Array]] = [[] for _ in range(6)]
    for a in q5:
        for b in q6:
            data.qpos[:] = 0.0
            data.qpos[joints[1].qposadr[0]] = a
            data.qpos[joints[2].qposadr[0]] = b
            mujoco.mj_kinematics(model, data)
            ids = [int(j.id) for j in joints]
            rows[0].append(data.xanchor[ids].copy())
            rows[1].append(data.xaxis[ids].copy())
            rows[2].append(data.xipos[bodies].copy())
            rows[3].append(data.ximat[bodies].reshape(3, 3, 3).copy())
            rows[4].append(data.xpos[bodies[2]].copy())
            rows[5].append(data.xmat[bodies[2]].reshape(3, 3).copy())
    anchor, axis, com, rot, pos6, rot6 = (np.array(r) for r in rows)
    return _WristPoses(
        anchor, axis, model.body_mass[bodies].copy(), com, rot, model.body_inertia[bodies].copy(), pos6, rot6
    )


def wrist_moments(payload: Payload | None) -> dict[str, Array]:
    """The wrist drives' loads with `payload` on the flange (None: the wrist alone), joints 4-6, each
    the worst over the wrist poses: "static" (3,) [N m], the weight of the links each joint turns and of
    the load times their centre of mass's distance from its axis (gravity across it, as some arm pose
    puts it); "inertia" (3,) [kg m^2], theirs about the axis (the motor's armature not included);
    "dynamic" (3,) [N m], that inertia times `REFERENCE_ACCEL`."""
    static, inertia = _moments(payload)
    return {
        "static": np.array(static),
        "inertia": np.array(inertia),
        "dynamic": np.array(inertia) * REFERENCE_ACCEL,
    }


@functools.lru_cache(maxsize=64)
def _moments(payload: Payload | None) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """`wrist_moments`' static moments [N m] and inertias [kg m^2], joints 4-6 (cached per payload)."""
    w = _wrist_poses()
    masses = [float(m) for m in w.mass]
    coms = [w.com[:, i] for i in range(3)]
    inertias = [np.einsum("nij,j,nkj->nik", w.rot[:, i], w.moments[i], w.rot[:, i]) for i in range(3)]
    if payload is not None:  # a body on link 6 at the centre of mass, principal axes along the flange's
        local = FLANGE_IN_FRAME6[:3, 3] + FLANGE_IN_FRAME6[:3, :3] @ np.array(payload.com)
        rot = w.frame6_rot @ FLANGE_IN_FRAME6[:3, :3]
        masses.append(payload.mass)
        coms.append(w.frame6_pos + w.frame6_rot @ local)
        inertias.append(np.einsum("nij,j,nkj->nik", rot, np.array(payload.inertia), rot))
    static, inertia = [], []
    for j in range(3):
        moved = [*range(j, 3), *range(3, len(masses))]  # what joint j turns: links j+4..6 and the load
        axis, anchor = w.axis[:, j], w.anchor[:, j]
        first = sum(masses[b] * (coms[b] - anchor) for b in moved)
        static.append(GRAVITY * float(np.linalg.norm(np.cross(axis, first), axis=1).max()))
        spin = sum(
            np.einsum("ni,nik,nk->n", axis, inertias[b], axis)
            + masses[b] * np.linalg.norm(np.cross(axis, coms[b] - anchor), axis=1) ** 2
            for b in moved
        )
        inertia.append(float(np.max(spin)))
    return tuple(static), tuple(inertia)


def _exceeded(payload: Payload, limits: Array) -> list[tuple[str, int, float]]:
    """The wrist limits `payload` exceeds: ("static" or "dynamic", joint index 0-2, moment [N m])."""
    moments = wrist_moments(payload)
    return [
        (kind, j, float(moments[kind][j]))
        for kind in ("static", "dynamic")
        for j in range(3)
        if moments[kind][j] > limits[3 + j]
    ]


def load_limit_mm(payload: Payload, limits: Array) -> float:
    """How far [mm] the payload's centre of mass may be from the flange centre in its own direction (z
    out of the flange where it is at the centre; mass and inertia kept) before a wrist limit `limits`
    (6,) [N m] is exceeded (`check_wrist_moment`'s checks); 0 where it is over even at the flange."""
    com = np.array(payload.com)
    length = float(np.linalg.norm(com))
    direction = com / length if length > 0 else np.array([0.0, 0.0, 1.0])

    def fits(d: float) -> bool:
        c = direction * d
        return not _exceeded(Payload(payload.mass, (c[0], c[1], c[2]), payload.inertia), limits)

    if not fits(0.0):
        return 0.0
    low, high = 0.0, 1.0
    while high - low > 1e-4:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if fits(mid) else (low, mid)
    return 1e3 * low


def check_wrist_moment(payload: Payload, limits: Array) -> None:
    """InputError where the payload with the wrist's own links (4-6, from the MJCF) could load a wrist
    drive beyond its limit `limits` (6,) [N m] in some wrist pose: the static moment (their weight) or
    the dynamic moment (their inertia about the axis times `REFERENCE_ACCEL`), joints 4, 5, 6 (see
    `wrist_moments`). The load diagram's check, before the run."""
    over = _exceeded(payload, limits)
    if not over:
        return
    cm = ", ".join(f"{n} {1e3 * c:g}" for n, c in zip("XYZ", payload.com, strict=True))
    worst: dict[str, tuple[int, float]] = {}  # each kind's worst joint
    for kind, j, moment in over:
        if kind not in worst or moment / limits[3 + j] > worst[kind][1] / limits[3 + worst[kind][0]]:
            worst[kind] = (j, moment)
    parts = [
        f"its {kind} moment on joint {j + 4} reaches {moment:.1f} N m, over the drive's limit of"
        f" {limits[3 + j]:g} N m ({moment / limits[3 + j]:.2f}x)"
        for kind, (j, moment) in worst.items()
    ]
    raise InputError(
        f"{payload.mass:g} kg with its centre of mass at CM {{{cm}}} mm in the flange frame is outside the"
        f" KR5's load diagram (wrist links 4-6 included, worst wrist pose; static: the weight, dynamic: the"
        f" inertia times {', '.join(f'{a:g}' for a in REFERENCE_ACCEL)} rad/s^2 on joints 4-6): "
        + "; ".join(parts)
        + f". Bring the centre of mass closer to the flange (at {payload.mass:g} kg at most"
        f" {load_limit_mm(payload, limits):.0f} mm from its centre in this direction), lighten the load or"
        " reduce its inertia",
        arg="payload",
    )


def believed_at(mass_kg: float, real_load: Payload | None) -> Payload:
    """A believed load of `mass_kg` [kg] at the real load's centre of mass, its inertia scaled by the
    mass (no real load: at the flange, `make_payload`'s default inertia).

    Args:
        mass_kg: the believed mass [kg]
        real_load: the real load, or None
    """
    try:
        if real_load is None:
            return make_payload(mass_kg, name=f"{mass_kg:g} kg (believed)")
        scale = float(mass_kg) / real_load.mass
        return make_payload(
            mass_kg,
            [1e3 * c for c in real_load.com],
            [scale * j for j in real_load.inertia],
            name=f"{mass_kg:g} kg (believed)",
        )
    except InputError as exc:
        raise InputError(exc.message, arg="believed_payload", value=mass_kg) from None


def check_belief(believed: Payload | str | float | None, real_load: Payload | None) -> Payload | None:
    """What the controller believes the load is: `KNOWN` (the real one), None or `NONE` (no load), a
    mass [kg] (`believed_at`: at the real load's centre of mass) or a Payload."""
    if believed is None or isinstance(believed, Payload):
        return believed
    if isinstance(believed, str) and believed in (KNOWN, NONE):
        return real_load if believed == KNOWN else None
    if isinstance(believed, Real) and not isinstance(believed, bool):
        return believed_at(float(believed), real_load)
    raise InputError(
        f"must be {KNOWN!r} (the real payload), None or {NONE!r} (no load), a mass [kg] or a Payload,"
        f" got {one_line(repr(believed), 60)}",
        arg="believed_payload",
    )


def weight_share(real_load: Payload | None, believed: Payload | None) -> float:
    """The share of the real payload's weight a controller believing `believed` compensates: the
    mass ratio (exact where both centres of mass coincide)."""
    if real_load is None or believed is None:
        return 0.0
    return believed.mass / real_load.mass if math.isfinite(believed.mass / real_load.mass) else 0.0
