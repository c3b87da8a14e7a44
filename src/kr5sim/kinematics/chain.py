"""Forward kinematics and the geometric Jacobian of a 6R serial arm from its standard DH table.

Paper eq. 1-4 and 12. Link transform (eq. 2): T_i = Rz(theta_i) Tz(b_i) Tx(a_i) Rx(alpha_i).
Everything is batched over the leading axes of q (..., n) [rad]. The chain is walked frame by frame
on the axes (x, y, z) and origin p of each frame, (..., 3) arrays, never on 4x4 matrices: with
w = -sin(th) x + cos(th) y,

    x' = cos(th) x + sin(th) y,  y' = cos(a) w + sin(a) z,  z' = -sin(a) w + cos(a) z,
    p' = p + b z + a_len x'.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Frame = tuple[Array, Array, Array, Array]  # x, y, z axes and origin p, each (3, ...): component first


def walk_chain(q: Array, a: Array, b: Array, alpha: Array) -> Iterator[Frame]:
    """Yield frames 0..n as (x, y, z, p) in the base frame; frame 0 is the base itself.

    Each vector is (3, ...) with the component on the first axis, so that the per-joint products
    run over contiguous batches.
    """
    batch = q.shape[:-1]
    x, y, z = (np.broadcast_to(axis.reshape(3, *([1] * len(batch))), (3, *batch)) for axis in np.eye(3))
    p = np.zeros((3, *batch))
    yield x, y, z, p
    ct, st = np.cos(q), np.sin(q)
    ca, sa = np.cos(alpha), np.sin(alpha)
    for i in range(q.shape[-1]):
        c, s = np.ascontiguousarray(ct[..., i]), np.ascontiguousarray(st[..., i])
        w = c * y - s * x
        p = p + b[i] * z
        x = c * x + s * y
        y, z = ca[i] * w + sa[i] * z, ca[i] * z - sa[i] * w
        p = p + a[i] * x
        yield x, y, z, p


def to_matrix(frame: Frame) -> Array:
    """(x, y, z, p), each (3, ...) -> homogeneous (..., 4, 4)."""
    out = np.zeros((*frame[0].shape[1:], 4, 4))
    for col, vec in enumerate(frame):
        out[..., :3, col] = np.moveaxis(vec, 0, -1)
    out[..., 3, 3] = 1.0
    return out


def end_frame(q: Array, a: Array, b: Array, alpha: Array) -> Array:
    """T = T1 ... Tn (eq. 1): q (..., n) -> (..., 4, 4)."""
    *_, last = walk_chain(q, a, b, alpha)
    return to_matrix(last)


def all_frames(q: Array, a: Array, b: Array, alpha: Array) -> Array:
    """Frames 0..n: q (..., n) -> (..., n + 1, 4, 4); frame 0 is the identity."""
    return np.stack([to_matrix(f) for f in walk_chain(q, a, b, alpha)], axis=-3)


def jacobian(q: Array, a: Array, b: Array, alpha: Array) -> Array:
    """Geometric Jacobian of eq. 12: q (..., n) -> (..., 6, n), rows [angular; linear].

    Column i is [e_i; e_i x (p_e - o_{i-1})] with e_i the z axis and o_{i-1} the origin of frame i-1.
    """
    frames = list(walk_chain(q, a, b, alpha))
    axes = np.stack([f[2] for f in frames[:-1]], axis=-1)  # (3, ..., n)
    arms = frames[-1][3][..., None] - np.stack([f[3] for f in frames[:-1]], axis=-1)
    lin = np.cross(axes, arms, axis=0)
    return np.moveaxis(np.concatenate([axes, lin], axis=0), 0, -2)


Vec = tuple[float, float, float]
DH = tuple[Sequence[float], Sequence[float], Sequence[float], Sequence[float]]  # a, b, cos, sin(alpha)


def chain_one(q: Sequence[float], dh: DH) -> tuple[list[Vec], list[Vec], tuple[Vec, Vec, Vec, Vec]]:
    """`walk_chain` for ONE configuration in plain floats: joint axes z_(i-1) and origins o_(i-1)
    (i = 1..n), and the end frame's (x, y, z, p).

    For the step-by-step planners, where numpy's per-call overhead on (3,) vectors would cost ten
    times the arithmetic. `dh` holds a, b and the twists' cosines and sines, precomputed.
    """
    x0, x1, x2, y0, y1, y2, z0, z1, z2 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0 = p1 = p2 = 0.0
    axes, origins = [], []
    for qi, ai, bi, ca, sa in zip(q, *dh, strict=True):
        axes.append((z0, z1, z2))
        origins.append((p0, p1, p2))
        c, s = math.cos(qi), math.sin(qi)
        w0, w1, w2 = c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2
        p0, p1, p2 = p0 + bi * z0, p1 + bi * z1, p2 + bi * z2
        x0, x1, x2 = c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2
        y0, y1, y2, z0, z1, z2 = (
            ca * w0 + sa * z0, ca * w1 + sa * z1, ca * w2 + sa * z2,
            ca * z0 - sa * w0, ca * z1 - sa * w1, ca * z2 - sa * w2,
        )  # fmt: skip
        p0, p1, p2 = p0 + ai * x0, p1 + ai * x1, p2 + ai * x2
    return axes, origins, ((x0, x1, x2), (y0, y1, y2), (z0, z1, z2), (p0, p1, p2))


def _cross(u: Vec, v: Vec) -> Vec:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def pose_and_jacobian_one(q: Sequence[float], dh: DH) -> tuple[Array, Array]:
    """End pose (4, 4) and geometric Jacobian (6, 6), rows [angular; linear], of ONE configuration."""
    axes, origins, (x, y, z, p) = chain_one(q, dh)
    cols = [
        (*e, *_cross(e, (p[0] - o[0], p[1] - o[1], p[2] - o[2]))) for e, o in zip(axes, origins, strict=True)
    ]
    pose = np.array(
        [[x[0], y[0], z[0], p[0]], [x[1], y[1], z[1], p[1]], [x[2], y[2], z[2], p[2]], [0.0, 0.0, 0.0, 1.0]]
    )
    return pose, np.array(cols).T


def _solve3(c1: Vec, c2: Vec, c3: Vec, rhs: Vec) -> Vec | None:
    """x with x1 c1 + x2 c2 + x3 c3 = rhs (Cramer's rule); None if the columns are dependent."""
    det = _dot(c1, _cross(c2, c3))
    if abs(det) < 1e-12:
        return None
    return (_dot(rhs, _cross(c2, c3)) / det, _dot(c1, _cross(rhs, c3)) / det, _dot(c1, _cross(c2, rhs)) / det)


def _dot(u: Vec, v: Vec) -> float:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def solve_jacobian_one(q: Sequence[float], dx: Sequence[float], dh: DH) -> list[float] | None:
    """dq = J(q)^-1 dx for ONE configuration of a wrist-partitioned arm (axes 4-6 meet at frame 4).

    dx = [angular (3); linear (3)] at the end point. Moving the linear part to the wrist centre c,
    v_c = v - w x (p - c), leaves J block-triangular: joints 1-3 alone give v_c, then joints 4-6 give
    the rest of w. Two 3x3 solves, the same dq as solving the 6x6 system. None if J is singular
    (shoulder, elbow or wrist singularity).
    """
    axes, origins, (_, _, _, p) = chain_one(q, dh)
    c = origins[4]  # the wrist centre: origin of frame 4 (b4 along z3 from frame 3)
    w: Vec = (dx[0], dx[1], dx[2])
    arm = _cross(w, (p[0] - c[0], p[1] - c[1], p[2] - c[2]))
    v_c = (dx[3] - arm[0], dx[4] - arm[1], dx[5] - arm[2])
    lin = [
        _cross(e, (c[0] - o[0], c[1] - o[1], c[2] - o[2])) for e, o in zip(axes[:3], origins[:3], strict=True)
    ]
    first = _solve3(lin[0], lin[1], lin[2], v_c)
    if first is None:
        return None
    rest = tuple(w[i] - sum(first[j] * axes[j][i] for j in range(3)) for i in range(3))
    last = _solve3(axes[3], axes[4], axes[5], rest)  # type: ignore[arg-type]
    if last is None:
        return None
    return [*first, *last]
