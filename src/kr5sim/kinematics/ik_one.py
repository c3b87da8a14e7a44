"""The closed form of `kr5sim.kinematics.ik` for ONE pose, in plain floats.

The same formulas as `ik_batch`, branch by branch: for one pose numpy's per-call overhead would cost
ten times the arithmetic (an online controller or a step planner solves one pose per tick).
tests/test_ik_fast.py checks that both give the same result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from kr5sim.kinematics.ik import (
    ELBOW_SIGN,
    ELBOW_TOL,
    EXACT_TOL,
    REACH_TOL,
    SHOULDER_TOL,
    WRIST_TOL,
    IKResult,
    reasons,
)

TWO_PI = 2.0 * math.pi
NAN = math.nan


class Geometry(NamedTuple):
    """What the closed form needs of the arm, as floats [m, rad]."""

    a1: float
    a2: float
    a3: float
    b1: float
    b4: float
    lever: tuple[float, float, float]  # the TCP in frame 6 [m]
    tool_rot: tuple[tuple[float, ...], ...] | None  # the TCP's axes in frame 6, None if frame 6's
    arm_l: float  # hypot(a3, b4)
    phi3: float  # atan2(b4, a3)
    lo: tuple[float, ...]  # joint limits (6,) [rad]
    hi: tuple[float, ...]


def geometry(
    a: Sequence[float],
    b: Sequence[float],
    limits: Sequence[Sequence[float]],
    tool: Sequence[Sequence[float]] | None = None,
) -> Geometry:
    """`Geometry` of a KR5-shaped DH table (a, b (6,) [m]) with joint limits (6, 2) [rad] and the TCP
    in frame 6 at the wrist centre, `tool` (4, 4) [m] (default: b[5] along axis 6)."""
    a1, a2, a3, b1, b4 = float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[3])
    lo = tuple(float(lim[0]) for lim in limits)
    hi = tuple(float(lim[1]) for lim in limits)
    if tool is None:
        lever, rot = (0.0, 0.0, float(b[5])), None
    else:
        lever = (float(tool[0][3]), float(tool[1][3]), float(tool[2][3]))
        rows = tuple(tuple(float(x) for x in row[:3]) for row in tool[:3])
        rot = None if rows == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)) else rows
    return Geometry(a1, a2, a3, b1, b4, lever, rot, math.hypot(a3, b4), math.atan2(b4, a3), lo, hi)


def _fit(t: float, lo: float, hi: float, ref: float | None) -> tuple[float, bool]:
    """`geometry.angles.equivalent_in_limits` of one angle [rad]: (angle, whether it is in range)."""
    if t != t:  # NaN
        return t, False
    if ref is None:
        nearest = t if -math.pi < t <= math.pi else t - TWO_PI * math.ceil((t - math.pi) / TWO_PI)
    else:
        nearest = t + TWO_PI * round((ref - t) / TWO_PI)
    if lo <= nearest <= hi:
        return nearest, True
    cand = nearest - TWO_PI if nearest > hi else nearest + TWO_PI
    return (cand, True) if lo <= cand <= hi else (nearest, False)


def solve_one(
    pose: Sequence[Sequence[float]], g: Geometry, q_ref: Sequence[float] | None, check: bool
) -> IKResult:
    """All eight branches of one pose (4, 4) [m] (nested floats): `IKResult` with batch shape ()."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _frame6_rotation(pose, g)
    px, py, pz = pose[0][3], pose[1][3], pose[2][3]
    ref = (0.0,) * 6 if q_ref is None else tuple(q_ref)
    lx, ly, lz = g.lever
    cx, cy, cz = (  # C = p - R6 lever
        px - lx * r00 - ly * r01 - lz * r02,
        py - lx * r10 - ly * r11 - lz * r12,
        pz - lx * r20 - ly * r21 - lz * r22,
    )
    radius = math.hypot(cx, cy)
    th1_front = ref[0] if radius < EXACT_TOL else math.atan2(cy, cx)
    y_arm = cz - g.b1
    raw: list[list[float]] = []  # per branch: the six angles before they are put in limits
    flags: list[tuple[bool, bool, bool]] = []  # per branch: exists, wrist and elbow singular
    res: list[tuple[float, float]] = []
    for shoulder in (0, 1):
        x_arm = (radius if shoulder == 0 else -radius) - g.a1
        k = (x_arm * x_arm + y_arm * y_arm - g.a2 * g.a2 - g.arm_l * g.arm_l) / (2.0 * g.a2 * g.arm_l)
        if abs(k) > 1.0 + REACH_TOL:
            raw += [[NAN] * 6] * 4
            flags += [(False, False, False)] * 4
            res += [(NAN, NAN)] * 4
            continue
        k = min(1.0, max(-1.0, k))
        bend = math.acos(k)
        beta = math.atan2(g.arm_l * math.sqrt((1.0 - k) * (1.0 + k)), g.a2 + g.arm_l * k)
        gamma = math.atan2(y_arm, x_arm)
        elbow_singular = bend < ELBOW_TOL or bend > math.pi - ELBOW_TOL
        th1 = th1_front + math.pi * shoulder
        c1, s1 = math.cos(th1), math.sin(th1)
        h = (c1 * r00 + s1 * r10, c1 * r01 + s1 * r11, c1 * r02 + s1 * r12)
        row1 = (s1 * r00 - c1 * r10, s1 * r01 - c1 * r11, s1 * r02 - c1 * r12)
        for elbow in (0, 1):
            sign = ELBOW_SIGN[shoulder][elbow]
            th2, th3 = gamma - sign * beta, g.phi3 + sign * bend
            c23, s23 = math.cos(th2 + th3), math.sin(th2 + th3)
            row0 = (c23 * h[0] + s23 * r20, c23 * h[1] + s23 * r21, c23 * h[2] + s23 * r22)
            row2 = (s23 * h[0] - c23 * r20, s23 * h[1] - c23 * r21, s23 * h[2] - c23 * r22)
            sin5 = math.hypot(row0[2], row1[2])
            th4 = ref[3] if sin5 < EXACT_TOL else math.atan2(row1[2], row0[2])
            c4, s4 = math.cos(th4), math.sin(th4)
            th5 = math.atan2(c4 * row0[2] + s4 * row1[2], row2[2])
            th5 = abs(th5) if sin5 < EXACT_TOL else th5
            th6 = math.atan2(c4 * row1[0] - s4 * row0[0], c4 * row1[1] - s4 * row0[1])
            raw += [[th1, th2, th3, th4, th5, th6], [th1, th2, th3, th4 + math.pi, -th5, th6 + math.pi]]
            flags += [(True, sin5 < WRIST_TOL, elbow_singular)] * 2
            if check:
                cs = (c1, s1, c23, s23, math.cos(th2), math.sin(th2))
                res += [_residual(g, cs, (c4, s4, th5, th6), (row0, row1, row2), (px, py, pz))] * 2
            else:
                res += [(NAN, NAN)] * 2
    q, ok = _in_limits(raw, g, None if q_ref is None else ref)
    return _result(np.array(q), np.array(ok), np.array(flags), np.array(res), (radius, y_arm), g)


def _in_limits(
    raw: list[list[float]], g: Geometry, ref: tuple[float, ...] | None
) -> tuple[list[list[float]], list[list[bool]]]:
    """Each branch's angles (8 x 6) [rad] as their equivalents in limits, and whether each is in range."""
    q, ok = [], []
    for row in raw:
        q_row, ok_row = [], []
        for j, t in enumerate(row):
            lo, hi = g.lo[j], g.hi[j]
            near = -math.pi < t <= math.pi if ref is None else abs(ref[j] - t) < math.pi
            fit = (t, True) if near and lo <= t <= hi else _fit(t, lo, hi, None if ref is None else ref[j])
            q_row.append(fit[0])
            ok_row.append(fit[1])
        q.append(q_row)
        ok.append(ok_row)
    return q, ok


def _frame6_rotation(pose: Sequence[Sequence[float]], g: Geometry) -> tuple[tuple[float, float, float], ...]:
    """The rows of frame 6's target rotation, R R_tool^T, from the TCP pose's rows."""
    rows = pose[0][:3], pose[1][:3], pose[2][:3]
    if g.tool_rot is None:
        return rows  # type: ignore[return-value]
    return tuple(tuple(r[0] * t[0] + r[1] * t[1] + r[2] * t[2] for t in g.tool_rot) for r in rows)  # type: ignore[misc]


def _residual(
    g: Geometry,
    arm: tuple[float, ...],
    wrist: tuple[float, float, float, float],
    rows: tuple[tuple[float, float, float], ...],
    p: tuple[float, float, float],
) -> tuple[float, float]:
    """`ik_batch._residuals` of one (shoulder, elbow): FK position [m] and orientation [rad] error."""
    c1, s1, c23, s23, c2, s2 = arm
    c4, s4, th5, th6 = wrist
    c5, s5, c6, s6 = math.cos(th5), math.sin(th5), math.cos(th6), math.sin(th6)
    # R36(th) = [[c4 c5 c6 - s4 s6, -c4 c5 s6 - s4 c6, u], [s4 c5 c6 + c4 s6, -s4 c5 s6 + c4 c6, v],
    # [-s5 c6, s5 s6, w]]; E = R36^T M with M = R03^T R (`rows`); angle from tr E and E's skew part
    u, v, w = c4 * s5, s4 * s5, c5
    a00, a01 = c4 * c5 * c6 - s4 * s6, -c4 * c5 * s6 - s4 * c6
    a10, a11 = s4 * c5 * c6 + c4 * s6, -s4 * c5 * s6 + c4 * c6
    a20, a21 = -s5 * c6, s5 * s6
    # the TCP: C + R03 R36 l, l the lever in frame 6
    lx, ly, lz = g.lever
    l0, l1, l2 = a00 * lx + a01 * ly + u * lz, a10 * lx + a11 * ly + v * lz, a20 * lx + a21 * ly + w * lz
    ext = g.a1 + g.a2 * c2 + g.a3 * c23 + g.b4 * s23
    turned = c23 * l0 + s23 * l2
    ex = c1 * ext + c1 * turned + s1 * l1 - p[0]
    ey = s1 * ext + s1 * turned - c1 * l1 - p[1]
    ez = g.b1 + g.a2 * s2 + g.a3 * s23 - g.b4 * c23 + s23 * l0 - c23 * l2 - p[2]
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = rows
    e00, e11, e22 = (
        a00 * m00 + a10 * m10 + a20 * m20,
        a01 * m01 + a11 * m11 + a21 * m21,
        u * m02 + v * m12 + w * m22,
    )
    e01, e10 = a00 * m01 + a10 * m11 + a20 * m21, a01 * m00 + a11 * m10 + a21 * m20
    e02, e20 = a00 * m02 + a10 * m12 + a20 * m22, u * m00 + v * m10 + w * m20
    e12, e21 = a01 * m02 + a11 * m12 + a21 * m22, u * m01 + v * m11 + w * m21
    vee = math.sqrt((e21 - e12) ** 2 + (e02 - e20) ** 2 + (e10 - e01) ** 2)
    angle = math.atan2(vee / 2.0, (e00 + e11 + e22 - 1.0) / 2.0)
    return math.sqrt(ex * ex + ey * ey + ez * ez), angle


def _result(
    q: NDArray[np.float64],
    ok: NDArray[np.bool_],
    flags: NDArray[np.bool_],
    res: NDArray[np.float64],
    arm_plane: tuple[float, float],
    g: Geometry,
) -> IKResult:
    """`IKResult` of batch shape () from the branches' angles and in-range flags (8, 6), their
    existence and singularity flags (8, 3) and residuals (8, 2); `arm_plane`: the wrist centre's
    distance from axis 1 and height above the shoulder [m]."""
    exists = flags[:, 0]
    violations = exists[:, None] & ~ok
    within = exists & ok.all(axis=-1)
    radius, y_arm = arm_plane
    if within.any():
        reason = np.array("", dtype=object)
    else:
        reach = np.array([math.hypot(radius - g.a1, y_arm)])
        shape = ((g.a1, g.a2, g.a3), (g.b1, 0.0, 0.0, g.b4))
        reason = reasons(exists[None], violations[None], within[None], reach, *shape).reshape(())
    return IKResult(
        q=q,
        exists=exists,
        within_limits=within,
        violations=violations,
        residual_m=res[:, 0],
        residual_rad=res[:, 1],
        wrist_singular=flags[:, 1],
        shoulder_singular=exists & (radius < SHOULDER_TOL),
        elbow_singular=flags[:, 2],
        reason=reason,
    )
