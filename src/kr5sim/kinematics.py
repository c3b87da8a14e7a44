"""Forward kinematics and the geometric Jacobian of a 6R serial arm from its standard DH table.

Paper eq. 1-4 and 12. Link transform (eq. 2): T_i = Rz(theta_i) Tz(b_i) Tx(a_i) Rx(alpha_i).
Everything is batched over the leading axes of q (..., n) [rad]. The chain is walked frame by frame
on the axes (x, y, z) and origin p of each frame, (..., 3) arrays, never on 4x4 matrices: with
w = -sin(th) x + cos(th) y,

    x' = cos(th) x + sin(th) y,  y' = cos(a) w + sin(a) z,  z' = -sin(a) w + cos(a) z,
    p' = p + b z + a_len x'.
"""

from __future__ import annotations

from collections.abc import Iterator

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
