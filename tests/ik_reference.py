"""The broadcast closed-form IK that `kinematics/ik_batch.py` replaced (2026-12-15), kept as the
reference the fast paths are tested against (tests/test_ik_fast.py): the same maths on (B, 2, 2, ...)
arrays, FK residuals from the DH chain. The result type, tolerances and reasons are the package's."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from kr5sim.geometry.angles import equivalent_in_limits
from kr5sim.geometry.rotations import rotation_angle
from kr5sim.kinematics.chain import end_frame
from kr5sim.kinematics.ik import (
    ELBOW_TOL,
    EXACT_TOL,
    REACH_TOL,
    SHOULDER_TOL,
    WRIST_TOL,
    IKResult,
    _reason,
    check_kr5_structure,
)

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

_ELBOW_SIGN = np.array([[-1.0, 1.0], [1.0, -1.0]])
_WRIST_SIGN = np.array([1.0, -1.0])


class _Arm(NamedTuple):
    """Joints 1-3 per (shoulder, elbow) for a batch B: th1 (B, 2), th2 and th3 (B, 2, 2)."""

    th1: Array
    th2: Array
    th3: Array
    exists: Mask  # (B, 2) per shoulder: the wrist centre is within reach
    elbow_singular: Mask  # (B, 2)
    radius: Array  # (B,) the wrist centre's distance from axis 1 [m]
    reach: Array  # (B,) its distance from the shoulder (front) [m]


def _arm(centre: Array, a: Array, b: Array, ref: Array) -> _Arm:
    """Joints 1-3 from the wrist centre C (B, 3) [m]; NaN where a branch does not exist (the NaN then
    flows into all its angles)."""
    a1, a2, a3, b1, b4 = a[0], a[1], a[2], b[0], b[3]
    arm_l, phi3 = np.hypot(a3, b4), np.arctan2(b4, a3)
    # shoulder: theta1 and the arm-plane coordinates (X, Y) of C, per shoulder: (B, 2)
    radius = np.hypot(centre[..., 0], centre[..., 1])
    th1_front = np.where(radius < EXACT_TOL, ref[..., 0], np.arctan2(centre[..., 1], centre[..., 0]))
    th1 = th1_front[..., None] + np.array([0.0, np.pi])
    x_arm = radius[..., None] * np.array([1.0, -1.0]) - a1
    y_arm = (centre[..., 2] - b1)[..., None]
    # elbow: cos(th3 - phi3) = k per shoulder, then th2, th3 per (shoulder, elbow): (B, 2, 2)
    dist_sq = x_arm**2 + y_arm**2
    k = (dist_sq - a2**2 - arm_l**2) / (2.0 * a2 * arm_l)
    exists = np.abs(k) <= 1.0 + REACH_TOL
    bend = np.arccos(np.where(exists, np.clip(k, -1.0, 1.0), np.nan))
    elbow_singular = exists & ((bend < ELBOW_TOL) | (bend > np.pi - ELBOW_TOL))
    th3 = phi3 + _ELBOW_SIGN * bend[..., :, None]
    c3, s3 = np.cos(th3), np.sin(th3)
    th2 = np.arctan2(y_arm, x_arm)[..., None] - np.arctan2(a3 * s3 - b4 * c3, a2 + a3 * c3 + b4 * s3)
    th1 = np.where(exists, th1, np.nan)
    return _Arm(th1, th2, th3, exists, elbow_singular, radius, np.sqrt(dist_sq[..., 0]))


def _wrist(rot: Array, arm: _Arm, ref: Array) -> tuple[Array, Array, Array, Array]:
    """Joints 4-6 per (shoulder, elbow, wrist), (B, 2, 2, 2) each, and |sin th5| per (shoulder,
    elbow), (B, 2, 2).

    R36 = R03^T R = Rz(th4) Ry(th5) Rz(th6). With this DH table R03 = [[c1 c23, s1, c1 s23],
    [s1 c23, -c1, s1 s23], [s23, 0, -c23]]; row i of R36 is column i of R03 times R.
    """
    c1, s1 = np.cos(arm.th1)[..., None, None], np.sin(arm.th1)[..., None, None]  # (B, 2, 1, 1)
    c23, s23 = np.cos(arm.th2 + arm.th3)[..., None], np.sin(arm.th2 + arm.th3)[..., None]  # (B, 2, 2, 1)
    r0, r1, r2 = (rot[..., None, None, j, :] for j in range(3))  # rows of R, (B, 1, 1, 3)
    row0 = c23 * (c1 * r0 + s1 * r1) + s23 * r2
    row1 = s1 * r0 - c1 * r1
    row2 = s23 * (c1 * r0 + s1 * r1) - c23 * r2
    sin5 = np.hypot(row0[..., 2], row1[..., 2])  # (B, 2, 2)
    undefined = (sin5 < EXACT_TOL)[..., None]
    th4 = np.arctan2(_WRIST_SIGN * row1[..., 2, None], _WRIST_SIGN * row0[..., 2, None])
    th4 = np.where(undefined, ref[..., None, None, 3:4] + np.array([0.0, np.pi]), th4)
    # Rz(-th4) R36 = Ry(th5) Rz(th6): th5 from its entries (0, 2), (2, 2); th6 from (1, 0), (1, 1)
    c4, s4 = np.cos(th4), np.sin(th4)
    th5 = np.arctan2(c4 * row0[..., None, 2] + s4 * row1[..., None, 2], row2[..., None, 2])
    th5 = np.where(undefined, np.copysign(np.abs(th5), _WRIST_SIGN), th5)
    th6 = np.arctan2(
        c4 * row1[..., None, 0] - s4 * row0[..., None, 0], c4 * row1[..., None, 1] - s4 * row0[..., None, 1]
    )
    return th4, th5, th6, sin5


def _in_limits(
    arm: _Arm, wrist: tuple[Array, Array, Array], limits: Array, ref: Array, given: bool
) -> tuple[Array, Mask]:
    """Multi-turn equivalents inside the limits, arm and wrist apart (the arm has 4 values a pose):
    q (B, 8, 6) and per joint whether one exists (B, 8, 6)."""
    lo, hi = limits[:, 0], limits[:, 1]
    th4 = wrist[0]
    batch = th4.shape[:-3]
    joints = np.stack([np.broadcast_to(arm.th1[..., None], arm.th2.shape), arm.th2, arm.th3], axis=-1)
    arm_q, arm_ok = equivalent_in_limits(joints, lo[:3], hi[:3], ref[..., None, None, :3] if given else None)
    wrist_q, wrist_ok = equivalent_in_limits(
        np.stack(wrist, axis=-1), lo[3:], hi[3:], ref[..., None, None, None, 3:] if given else None
    )
    q = np.empty((*batch, 2, 2, 2, 6))
    q[..., :3], q[..., 3:] = arm_q[..., None, :], wrist_q
    ok = np.empty(q.shape, dtype=bool)
    ok[..., :3], ok[..., 3:] = arm_ok[..., None, :], wrist_ok
    return q.reshape(*batch, 8, 6), ok.reshape(*batch, 8, 6)


def _reasons(
    arm: _Arm, exists: Mask, violations: Mask, within: Mask, a: Array, b: Array
) -> NDArray[np.object_]:
    """(B,) "" where some branch is usable, else why the pose is unreachable."""
    batch = exists.shape[:-1]
    out = np.full(int(np.prod(batch)), "", dtype=object)
    unusable = ~within.reshape(-1, 8).any(axis=-1)
    if unusable.any():
        arm_l = np.hypot(a[2], b[3])
        shell = (abs(a[1] - arm_l), a[1] + arm_l)
        dist = arm.reach.reshape(-1)
        ex, vio = exists.reshape(-1, 8), violations.reshape(-1, 8, 6)
        for i in np.flatnonzero(unusable):
            out[i] = _reason(ex[i], vio[i], float(dist[i]), shell)
    return out.reshape(batch)


def solve(
    pose: Array,
    a: Array,
    b: Array,
    alpha: Array,
    limits: Array,
    q_ref: Array | None = None,
    check: bool = True,
) -> IKResult:
    """All eight branches for poses (B, 4, 4) [m]; see `IKResult`.

    Args:
        a, b, alpha: DH columns (6,) of a KR5-shaped arm (`check_kr5_structure`).
        limits: (6, 2) joint limits [rad].
        q_ref: (B, 6) or (6,) previous joint angles [rad]: equivalents nearest them are returned and
            undefined angles at exact singularities keep their value. Default: none (Algorithm 1).
        check: compute the FK residuals (costs about a third of the time); NaN when False.
    """
    check_kr5_structure(a, b, alpha)
    batch = pose.shape[:-2]
    ref = np.zeros((*batch, 6)) if q_ref is None else np.broadcast_to(q_ref, (*batch, 6))
    rot, p = pose[..., :3, :3], pose[..., :3, 3]
    arm = _arm(p - b[5] * rot[..., :, 2], a, b, ref)
    th4, th5, th6, sin5 = _wrist(rot, arm, ref)
    q, ok = _in_limits(arm, (th4, th5, th6), limits, ref, q_ref is not None)
    shape8 = (*batch, 8)
    exists = np.broadcast_to(arm.exists[..., :, None, None], th4.shape).reshape(shape8)
    violations = exists[..., None] & ~ok
    within = exists & ok.all(axis=-1)
    if check:
        fk = end_frame(np.where(exists[..., None], q, 0.0), a, b, alpha)
        res_m = np.where(exists, np.linalg.norm(fk[..., :3, 3] - p[..., None, :], axis=-1), np.nan)
        res_rad = np.where(exists, rotation_angle(fk[..., :3, :3], rot[..., None, :, :]), np.nan)
    else:
        res_m = res_rad = np.full(shape8, np.nan)
    return IKResult(
        q=q,
        exists=exists,
        within_limits=within,
        violations=violations,
        residual_m=res_m,
        residual_rad=res_rad,
        wrist_singular=exists & np.broadcast_to((sin5 < WRIST_TOL)[..., None], th4.shape).reshape(shape8),
        shoulder_singular=exists & (arm.radius < SHOULDER_TOL)[..., None],
        elbow_singular=exists
        & np.broadcast_to(arm.elbow_singular[..., None, None], th4.shape).reshape(shape8),
        reason=_reasons(arm, exists, violations, within, a, b),
    )
