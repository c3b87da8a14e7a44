"""KUKA's Status and Turn: which of the eight IK branches, and which multi-turn equivalent, a pose means.

An E6POS names a pose by X, Y, Z, A, B, C and picks the configuration by S (status) and T (turn). The
bits, in KUKA's axis values A1..A6 [deg] (`geometry.theta_to_kuka_axes`: theta = -A1, -A2, 90 deg - A3,
-A4, -A5, -A6):

    S bit 0  1: the wrist centre (where axes 4, 5, 6 meet) has x < 0 in the A1 frame (the base frame
             turned with axis 1): the overhead area, behind axis 1. 0: x > 0, the basic area.
    S bit 1  1: A3 >= the stretched-elbow angle A3s, the angle at which arm and forearm are in line
             (the wrist centre on the line through axes 2 and 3). 0: A3 < A3s. For an arm whose axes 3
             and 4 intersect A3s is 0; with the A3-A4 offset a3 and the forearm b4 it is
             atan2(a3, b4): +10.95 deg for the KR5 Arc (a3 = 120 mm, b4 = 620 mm).
    S bit 2  1: -180 <= A5 < 0 or A5 >= 180 deg. 0: 0 <= A5 < 180 or A5 < -180 deg.
    S bits 3..7 choose no configuration (KUKA: unused, or set when taught on an absolutely accurate
             arm); they are accepted and ignored.
    T bit i  1: A(i+1) < 0 deg; 0: A(i+1) >= 0 deg (bits 0..5 for A1..A6).

KUKA's home A = (0, -90, 90, 0, 0, 0) is S 2 ('B010'), T 2 ('B000010').

Sources (they agree on every bit above unless said): KUKA System Software 5.2, Expert Programming,
tables 2 and 3 (pp. 63-64: the turn table, the S bits with the A3 rule for arms with and without an
A3-A4 offset, the A5 ranges of bit 2); the same manual on the basic and overhead areas (the wrist root
point's x in the A1 coordinate system), quoted on robot-forum.com thread 7173; SkyeFire on
robot-forum.com thread 13092 ("KUKA KR5 Status and Turn bits": the same bits, A3's switching angle "0
if your A3 and A4 are co-planar", the A5 ranges); ISG's kernel manual, "Status & Turn (IS, IT)" (the
turn table; bit 0 "wrist behind axis A1"; bit 1 "wrist in front of the straight line through axes A2
and A3"; its bit 2 reads "A5 > 0", the other sign in ISG's own A5 convention, noted as legacy);
Siemens SINUMERIK's TU (bit i set for a negative axis angle); University of Augsburg's Robotics API,
`org.roboticsapi.device.kuka.kr.AbstractKr.getStatusTurnFor` (overhead: the wrist point's x < 0 in
axis 1's frame; A3's switching angle atan(a3 / b4); T: the negative axes); visose/Robots, the KRL
post-processor Krl.cs (T: the negative axes; S from the shoulder, elbow and wrist configuration flags).

In the paper's branch labels (`BRANCH_LABELS`, shoulder-elbow-wrist): bit 0 is the shoulder (back is
1), bit 1 is elbow "up" on the front shoulder and "down" on the back one (the labels follow the
shoulder, KUKA's bit follows A3 alone), bit 2 is the wrist: "noflip" (theta5 > 0, A5 < 0) is 1.

On a boundary (within STATUS_TOL: the wrist centre on axis 1, the elbow stretched, A5 = 0, an axis
at 0 deg for T) `status_turn` reads the value as exactly 0 (so a rounding -1e-17 deg gives the same
bits as 0), and `ik_status` takes such a bit as either value, so an S or T read from a configuration
on the boundary finds it again; several solutions fitting then, the nearest the reference wins.
"""

from __future__ import annotations

import itertools
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError, UnreachableError
from kr5sim.geometry import as_array, describe_pose, equivalent_in_limits, theta_to_kuka_axes
from kr5sim.kinematics.ik import BRANCH_LABELS, IKResult

Array = NDArray[np.float64]
Ints = NDArray[np.int_]


class Arm(Protocol):
    """What S and T need of the arm (`kr5sim.kinematics.KR5` has it): DH columns a, b [m], joint
    limits (6, 2) [rad], home (6,) [rad] and the closed-form IK."""

    a: Array
    b: Array
    joint_limits: Array
    home: Array

    def ik(self, pose: ArrayLike, q_ref: ArrayLike | None = None, check: bool = True) -> IKResult: ...


STATUS_TOL = 1e-9  # [m] for the overhead test, [rad] for angles: closer to a boundary, a bit fits both ways
"""Closer than this to a status or turn bit's boundary a bit fits both ways [m for the overhead test, rad
for angles]."""
MAX_S, MAX_T = 255, 63  # S is a byte (bits 3..7 unused here); T has one bit per axis A1..A6


def stretched_a3(robot: Arm) -> float:
    """A3s [deg]: KUKA's A3 at which arm and forearm are in line (S bit 1 switches there).

    Args:
        robot: the arm (a `KR5`)
    """
    return float(np.degrees(np.arctan2(robot.a[2], robot.b[3])))


def _bits(robot: Arm, q: Array) -> tuple[Ints, Ints, Ints, Ints]:
    """S and T of q (..., 6) [rad], and the bits of each that lie within STATUS_TOL of their boundary."""
    a, b = robot.a, robot.b
    th2, th3 = q[..., 1], q[..., 2]
    u = a[1] + a[2] * np.cos(th3) + b[3] * np.sin(th3)  # the wrist centre in frame 2, before theta2
    v = a[2] * np.sin(th3) - b[3] * np.cos(th3)
    front = a[0] + np.cos(th2) * u - np.sin(th2) * v  # its x in the A1 frame [m]
    axes = theta_to_kuka_axes(q)
    elbow = (axes[..., 2] - stretched_a3(robot) + 180.0) % 360.0 - 180.0  # A3 - A3s in [-180, 180)
    tol_deg = np.degrees(STATUS_TOL)
    s_loose = [np.abs(front) < STATUS_TOL, np.abs(elbow) < tol_deg, np.abs(axes[..., 4]) < tol_deg]
    t_loose = np.abs(axes) < tol_deg
    # on a boundary (rounding's -1e-17 included) a value reads as 0: the same bits every time
    front, elbow, axes = (
        np.where(s_loose[0], 0.0, front),
        np.where(s_loose[1], 0.0, elbow),
        np.where(t_loose, 0.0, axes),
    )
    a5 = axes[..., 4]
    s_bits = [front < 0.0, elbow >= 0.0, ((a5 >= -180.0) & (a5 < 0.0)) | (a5 >= 180.0)]
    weights = 1 << np.arange(6)
    s = sum(bit.astype(np.int_) << i for i, bit in enumerate(s_bits))
    s_amb = sum(bit.astype(np.int_) << i for i, bit in enumerate(s_loose))
    t = ((axes < 0.0) * weights).sum(axis=-1)
    t_amb = (t_loose * weights).sum(axis=-1)
    return np.asarray(s), np.asarray(t), np.asarray(s_amb), np.asarray(t_amb)


def status_turn(robot: Arm, q: ArrayLike) -> tuple[Ints, Ints]:
    """KUKA's S and T of configurations q (..., 6) [rad] (DH theta): two int arrays (...) (see the
    module docstring for the bits).

    Args:
        robot: the arm (a `KR5`)
        q: configurations (..., 6) [rad]
    """
    s, t, _, _ = _bits(robot, as_array(q, (6,), "joint angles q"))
    return s, t


def check_code(value: object, name: str, *, turn: bool = False) -> int:
    """A status S (0..255) or, with `turn`, a turn T (0..63) as an int, else InputError naming `name`.

    Args:
        value: the status or turn given
        name: the argument's name, for the error message
        turn: check a turn T (0..63) instead of a status S (0..255)

    Raises:
        InputError: not an integer in range.
    """
    top = MAX_T if turn else MAX_S
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= int(value) <= top:
        what = "turn T: bits 0..5 for A1..A6 < 0" if top == MAX_T else "status S: bits 0..2"
        raise InputError(f"must be KUKA's {what}, an integer 0 to {top}, got {value!r}", arg=name)
    return int(value)


def kuka_bits(value: int, width: int) -> str:
    """KUKA's binary form of an S or T: 2, 3 -> 'B010'.

    Args:
        value: the status or turn
        width: number of binary digits (3 for S, 6 for T)
    """
    return f"B{value:0{width}b}"


def _turns(q: Array, lo: Array, hi: Array) -> list[Array]:
    """Every multi-turn equivalent of q (6,) [rad] with each joint inside [lo, hi]: at most two per
    joint (the lowest and the highest), none if a joint has none."""
    low, ok = equivalent_in_limits(q, lo, hi, reference=lo)
    high, _ = equivalent_in_limits(q, lo, hi, reference=hi)
    if not ok.all():
        return []
    choices = [sorted({float(x), float(y)}) for x, y in zip(low, high, strict=True)]
    return [np.array(c) for c in itertools.product(*choices)]


def ik_status(
    robot: Arm, pose: ArrayLike, s: int, t: int | None = None, q_ref: ArrayLike | None = None
) -> Array:
    """The configuration q (6,) [rad] a KRC moves to for a pose (4, 4) [m] with status S and turn T.

    The IK branch whose S is `s` and, among its multi-turn equivalents inside the joint limits, the
    one whose T is `t`; with `t` None (a PTP without T) the equivalent nearest `q_ref` (default
    `robot.home`), as a KRC takes the shortest way from where it stands. Where several fit (a bit
    on its boundary, the wrist singular) the nearest `q_ref` is taken.

    Args:
        robot: the arm (a `KR5`)
        pose: one pose (4, 4) [m]
        s: KUKA's status S (0..255; bits 0..2 count)
        t: KUKA's turn T (0..63), or None: the turn nearest `q_ref`
        q_ref: the configuration to stay nearest (6,) [rad]; None: `robot.home`

    Raises:
        InputError: s or t is not a status or turn (0..255, 0..63).
        UnreachableError: the pose has no branch inside the limits, no branch has this S, or no
            turn of the branches with this S has this T; the message says which S and T exist.
    """
    s_code = check_code(s, "s") & 0b111
    t_code = None if t is None else check_code(t, "t", turn=True)
    t_pose = as_array(pose, (4, 4), "pose")
    if t_pose.shape != (4, 4):
        raise InputError(f"takes one (4, 4) pose, got shape {t_pose.shape}", arg="pose")
    ref = robot.home if q_ref is None else as_array(q_ref, (6,), "q_ref")
    if ref.shape != (6,):
        raise InputError(f"must be one configuration (6,), got shape {ref.shape}", arg="q_ref")
    text = describe_pose(t_pose)
    res = robot.ik(t_pose, ref)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    cands = [(k, q) for k in np.flatnonzero(res.exists) for q in _turns(res.q[k], lo, hi)]
    if not cands:
        raise UnreachableError(str(res.reason.item()), pose=t_pose, pose_text=text)
    q_all = np.array([q for _, q in cands])
    s_all, t_all, s_amb, t_amb = _bits(robot, q_all)
    fit_s = ((s_all ^ s_code) & ~s_amb) == 0
    if not fit_s.any():
        have = sorted({f"{v} ({kuka_bits(v, 3)})" for v in s_all.tolist()})
        raise UnreachableError(
            f"no IK branch inside the joint limits has status S {s_code} ({kuka_bits(s_code, 3)}); its "
            f"branches have S {', '.join(have)}",
            pose=t_pose,
            pose_text=text,
        )
    fit = fit_s
    if t_code is not None:
        fit = fit_s & (((t_all ^ t_code) & ~t_amb) == 0)
        if not fit.any():
            labels = sorted({BRANCH_LABELS[cands[i][0]] for i in np.flatnonzero(fit_s)})
            have = sorted({f"{v} ({kuka_bits(v, 6)})" for v in t_all[fit_s].tolist()})
            raise UnreachableError(
                f"status S {s_code} ({kuka_bits(s_code, 3)}) is branch {', '.join(labels)}, but no turn of it"
                f" inside the joint limits has T {t_code} ({kuka_bits(t_code, 6)}); its turns have T"
                f" {', '.join(have)}",
                pose=t_pose,
                pose_text=text,
            )
    idx = np.flatnonzero(fit)
    best = idx[np.argmin(np.linalg.norm(q_all[idx] - ref, axis=-1))]
    out: Array = q_all[best]
    return out
