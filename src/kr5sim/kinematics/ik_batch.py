"""The closed form of `kr5sim.kinematics.ik`, batched: any number of poses, batch-last.

Every array here is (..., n) with the n poses on its last, contiguous axis and the branch indices
(shoulder, elbow, wrist) in front, so that each numpy operation runs over the whole batch at once;
the poses go through in blocks of `BLOCK`, whose arrays stay in the CPU's cache.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from kr5sim.geometry.angles import equivalent_in_limits
from kr5sim.kinematics.ik import (
    ELBOW_SIGN,
    ELBOW_TOL,
    EXACT_TOL,
    REACH_TOL,
    SHOULDER_TOL,
    WRIST_TOL,
    IKResult,
    check_kr5_structure,
    reasons,
)

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

BLOCK = 8192  # poses per block: about 0.5 MB per (2, 2, 2, n) array
_ELBOW_SIGN = np.array(ELBOW_SIGN)[:, :, None]  # th3 - phi3 = sign bend, (2, 2, 1)
_SHOULDER_SIDE = np.array([[1.0], [-1.0]])  # front, back: C's arm-plane abscissa is +-radius - a1
_BACK_TURN = np.array([[0.0], [np.pi]])  # th1 of the back shoulder is the front's + pi
_ROTATION = [0, 1, 2, 4, 5, 6, 8, 9, 10]  # flat indices of R in a 4 x 4 pose


class _Arm(NamedTuple):
    """Joints 1-3 for a batch of n poses, batch last: th1 (2, n) per shoulder, th2 and th3 (2, 2, n)
    per (shoulder, elbow); NaN where the branch does not exist (the NaN then flows into all its angles
    and residuals)."""

    th1: Array
    th2: Array
    th3: Array
    exists: Mask  # (2, n) per shoulder: the wrist centre is within reach
    elbow_singular: Mask  # (2, n)
    radius: Array  # (n,) the wrist centre's distance from axis 1 [m]
    reach: Array  # (n,) its distance from the shoulder (front) [m]


def _arm(centre: Array, a: Array, b: Array, ref: Array) -> _Arm:
    """Joints 1-3 from the wrist centre C (3, n) [m]; `ref` (6, n or 1) holds th1 on axis 1."""
    a1, a2, a3, b1, b4 = a[0], a[1], a[2], b[0], b[3]
    arm_l, phi3 = math.hypot(a3, b4), math.atan2(b4, a3)
    radius = np.hypot(centre[0], centre[1])
    th1 = np.arctan2(centre[1], centre[0])
    if (radius < EXACT_TOL).any():
        th1 = np.where(radius < EXACT_TOL, ref[0], th1)
    x_arm = radius * _SHOULDER_SIDE - a1  # (2, n): C in the arm plane, per shoulder
    y_arm = centre[2] - b1
    # elbow: k = cos(th3 - phi3) per shoulder; a3 c3 + b4 s3 = L k and a3 s3 - b4 c3 = +-L sqrt(1 - k^2)
    k = (x_arm**2 + y_arm**2 - a2**2 - arm_l**2) / (2.0 * a2 * arm_l)
    exists = np.abs(k) <= 1.0 + REACH_TOL
    k = np.where(exists, np.clip(k, -1.0, 1.0), np.nan)
    bend = np.arccos(k)
    beta = np.arctan2(arm_l * np.sqrt((1.0 - k) * (1.0 + k)), a2 + arm_l * k)
    th3 = phi3 + _ELBOW_SIGN * bend[:, None]
    th2 = np.arctan2(y_arm, x_arm)[:, None] - _ELBOW_SIGN * beta[:, None]
    elbow_singular = exists & ((bend < ELBOW_TOL) | (bend > np.pi - ELBOW_TOL))
    th1 = np.where(exists, th1 + _BACK_TURN, np.nan)
    return _Arm(th1, th2, th3, exists, elbow_singular, radius, np.hypot(x_arm[0], y_arm))


class _Wrist(NamedTuple):
    """Joints 4-6 of the no-flip wrist per (shoulder, elbow), (2, 2, n) each, their cosines and sines,
    and the rows of R36 = R03^T R they were solved from: (2, 2, 3, n) each (row1 is (2, 1, 3, n))."""

    th4: Array
    th5: Array
    th6: Array
    sin5: Array  # |sin th5|, (2, 2, n)
    cos_sin: tuple[Array, Array]  # of th4
    rows: tuple[Array, Array, Array]
    r03: tuple[Array, Array, Array, Array]  # c1, s1 (2, 1, n) and c23, s23 (2, 2, n)


def _wrist(rot: Array, arm: _Arm, ref: Array) -> _Wrist:
    """The no-flip wrist (the flip is th4 + pi, -th5, th6 + pi). `rot` (3, 3, n) is R[i, j].

    R36 = R03^T R = Rz(th4) Ry(th5) Rz(th6). With this DH table R03 = [[c1 c23, s1, c1 s23],
    [s1 c23, -c1, s1 s23], [s23, 0, -c23]]; row i of R36 is column i of R03 times R.
    """
    c1, s1 = np.cos(arm.th1)[:, None, None], np.sin(arm.th1)[:, None, None]  # (2, 1, 1, n)
    th23 = arm.th2 + arm.th3
    c23, s23 = np.cos(th23)[:, :, None], np.sin(th23)[:, :, None]  # (2, 2, 1, n)
    h = c1 * rot[0] + s1 * rot[1]
    row0 = c23 * h + s23 * rot[2]
    row1 = s1 * rot[0] - c1 * rot[1]
    row2 = s23 * h - c23 * rot[2]
    sin5 = np.hypot(row0[:, :, 2], row1[:, :, 2])
    th4 = np.arctan2(row1[:, :, 2], row0[:, :, 2])
    undefined = sin5 < EXACT_TOL
    exact = undefined.any()
    if exact:
        th4 = np.where(undefined, ref[3], th4)
    c4, s4 = np.cos(th4), np.sin(th4)
    th5 = np.arctan2(c4 * row0[:, :, 2] + s4 * row1[:, :, 2], row2[:, :, 2])
    if exact:
        th5 = np.where(undefined, np.abs(th5), th5)
    th6 = np.arctan2(c4 * row1[:, :, 0] - s4 * row0[:, :, 0], c4 * row1[:, :, 1] - s4 * row0[:, :, 1])
    r03 = (c1[:, :, 0], s1[:, :, 0], c23[:, :, 0], s23[:, :, 0])
    return _Wrist(th4, th5, th6, sin5, (c4, s4), (row0, row1, row2), r03)


def _residuals(arm: _Arm, wrist: _Wrist, a: Array, b: Array, p: Array, lever: Array) -> tuple[Array, Array]:
    """FK position [m] and orientation [rad] error per (shoulder, elbow), (2, 2, n) each, of the no-flip
    wrist: the flip (th4 + pi, -th5, th6 + pi) has the same R36, sign for sign, so the same errors.

    FK in the wrist-partitioned form: C(th1..3) + R03 R36 l for the TCP, l the tool's lever (3,) in
    frame 6 [m]; the orientation error is the angle between R36(th4..6) and R03^T R (the rows the
    wrist was solved from), which equals that between R03 R36 and R. tests/test_ik_fast.py checks
    both against the DH chain's FK.
    """
    a1, a2, a3, b1, b4 = a[0], a[1], a[2], b[0], b[3]
    c1, s1, c23, s23 = wrist.r03
    c2, s2 = np.cos(arm.th2), np.sin(arm.th2)
    c4, s4 = wrist.cos_sin
    c5, s5, c6, s6 = np.cos(wrist.th5), np.sin(wrist.th5), np.cos(wrist.th6), np.sin(wrist.th6)
    c5c6, c5s6 = c5 * c6, c5 * s6
    r36 = (
        (c4 * c5c6 - s4 * s6, -c4 * c5s6 - s4 * c6, c4 * s5),
        (s4 * c5c6 + c4 * s6, -s4 * c5s6 + c4 * c6, s4 * s5),
        (-s5 * c6, s5 * s6, c5),
    )
    # position: the wrist centre C plus the lever turned by R36, then by R03
    u, v, w = (sum(row[j] * lever[j] for j in range(3) if lever[j]) for row in r36)  # R36 l
    ext = a1 + a2 * c2 + a3 * c23 + b4 * s23
    err = (
        c1 * ext + c1 * (c23 * u + s23 * w) + s1 * v - p[0],
        s1 * ext + s1 * (c23 * u + s23 * w) - c1 * v - p[1],
        b1 + a2 * s2 + a3 * s23 - b4 * c23 + s23 * u - c23 * w - p[2],
    )
    res_m = np.sqrt(err[0] ** 2 + err[1] ** 2 + err[2] ** 2)
    # orientation: E = R36(th)^T M with M = R03^T R; angle = atan2(|vee E| / 2, (tr E - 1) / 2)
    m = [[row[:, :, j] for j in range(3)] for row in wrist.rows]

    def e(i: int, j: int) -> Array:  # (R36^T M)[i, j]
        out: Array = r36[0][i] * m[0][j] + r36[1][i] * m[1][j] + r36[2][i] * m[2][j]
        return out

    trace = e(0, 0) + e(1, 1) + e(2, 2)
    vee = np.sqrt((e(2, 1) - e(1, 2)) ** 2 + (e(0, 2) - e(2, 0)) ** 2 + (e(1, 0) - e(0, 1)) ** 2)
    return res_m, np.arctan2(vee / 2.0, (trace - 1.0) / 2.0)


def _joint_angles(arm: _Arm, wrist: _Wrist) -> Array:
    """All eight branches' joint angles, (8, 6, n), slot-major (slot = 4 shoulder + 2 elbow + wrist)."""
    n = arm.radius.shape[-1]
    q = np.empty((2, 2, 2, 6, n))
    q[:, :, :, 0] = arm.th1[:, None, None]
    q[:, :, :, 1] = arm.th2[:, :, None]
    q[:, :, :, 2] = arm.th3[:, :, None]
    q[:, :, 0, 3], q[:, :, 1, 3] = wrist.th4, wrist.th4 + np.pi
    q[:, :, 0, 4], q[:, :, 1, 4] = wrist.th5, -wrist.th5
    q[:, :, 0, 5], q[:, :, 1, 5] = wrist.th6, wrist.th6 + np.pi
    return q.reshape(8, 6, n)


def solve(
    pose: Array,
    a: Array,
    b: Array,
    alpha: Array,
    limits: Array,
    q_ref: Array | None = None,
    check: bool = True,
    tool: Array | None = None,
) -> IKResult:
    """All eight branches for TCP poses (B, 4, 4) [m]; see `IKResult`.

    Args:
        a, b, alpha: DH columns (6,) of a KR5-shaped arm (`check_kr5_structure`).
        limits: (6, 2) joint limits [rad].
        q_ref: (B, 6) or (6,) previous joint angles [rad]: equivalents nearest them are returned and
            undefined angles at exact singularities keep their value. Default: none (Algorithm 1).
        check: compute the FK residuals; NaN when False.
        tool: (4, 4) the TCP in DH frame 6 at the wrist centre [m]; default: b[5] along axis 6 (then
            b[5] is the lever; with a tool, b[5] is not used).
    """
    check_kr5_structure(a, b, alpha)
    if tool is None:
        tool = np.eye(4)
        tool[2, 3] = b[5]
    batch = pose.shape[:-2]
    n = math.prod(batch)
    flat = np.reshape(pose, (n, 16))
    refs = None if q_ref is None else np.reshape(q_ref, (6,) if np.ndim(q_ref) == 1 else (n, 6))
    out: dict[str, NDArray[Any]] = {}
    for start in range(0, max(n, 1), BLOCK):
        part = slice(start, start + BLOCK)
        ref = None if refs is None else refs if refs.ndim == 1 else refs[part]
        for name, value in _block(flat[part], ref, a, b, limits, check, tool).items():
            if n <= BLOCK:
                out[name] = value
            else:
                out.setdefault(name, np.empty((n, *value.shape[1:]), value.dtype))[part] = value
    shape8 = (*batch, 8)
    out["reason"] = reasons(out["exists"], out["violations"], out["within_limits"], out.pop("reach"), a, b)
    return IKResult(
        **{k: v.reshape(*shape8, *v.shape[2:]) if v.ndim > 1 else v.reshape(batch) for k, v in out.items()}
    )


def _block(
    flat: Array, q_ref: Array | None, a: Array, b: Array, limits: Array, check: bool, tool: Array
) -> dict[str, NDArray[Any]]:
    """`IKResult`'s fields (but the reasons) for k poses flattened to (k, 16), each (k, 8, ...), and
    the wrist centres' reach (k,)."""
    n = len(flat)
    m = np.ascontiguousarray(flat.T)  # m[4 i + j] is T[i, j], (n,)
    rot, p = m[_ROTATION].reshape(3, 3, n), m[[3, 7, 11]]
    if not np.array_equal(tool[:3, :3], np.eye(3)):  # frame 6's rotation: R R_tool^T
        rot = np.einsum("ikn,jk->ijn", rot, tool[:3, :3])
    lever = tool[:3, 3].tolist()
    centre = p.copy()
    for j in range(3):  # C = p - R6 lever
        if lever[j]:
            centre -= lever[j] * rot[:, j]
    ref = np.zeros((6, 1)) if q_ref is None else q_ref.reshape(6, 1) if q_ref.ndim == 1 else q_ref.T
    arm = _arm(centre, a, b, ref)
    wrist = _wrist(rot, arm, ref)
    q, ok = equivalent_in_limits(
        _joint_angles(arm, wrist), limits[:, :1], limits[:, 1:], None if q_ref is None else ref
    )
    exists = _per_branch(arm.exists[:, None, None])  # (n, 8)
    ok = ok.transpose(2, 0, 1)
    within = exists & ok.all(axis=-1)
    if check:
        res_m, res_rad = (_per_branch(r[:, :, None]) for r in _residuals(arm, wrist, a, b, p, lever))
    else:
        res_m = res_rad = np.full((n, 8), np.nan)
    return dict(
        q=np.ascontiguousarray(q.transpose(2, 0, 1)),
        exists=exists,
        within_limits=within,
        violations=exists[..., None] & ~ok,
        residual_m=res_m,
        residual_rad=res_rad,
        wrist_singular=_per_branch(wrist.sin5[:, :, None] < WRIST_TOL),  # sin5 is NaN where absent
        shoulder_singular=exists & (arm.radius < SHOULDER_TOL)[:, None],
        elbow_singular=_per_branch(arm.elbow_singular[:, None, None]),
        reach=arm.reach,
    )


def _per_branch(x: NDArray[Any]) -> NDArray[Any]:
    """A per-(shoulder, elbow, wrist) array, broadcastable to (2, 2, 2, n), as (n, 8) by slot."""
    n = x.shape[-1]
    out: NDArray[Any] = np.broadcast_to(x, (2, 2, 2, n)).reshape(8, n).T
    return out
