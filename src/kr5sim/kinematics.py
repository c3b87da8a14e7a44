"""Forward kinematics and the geometric Jacobian of a 6R serial arm from its standard DH table.

Paper eq. 1-4 and 12. Link transform (eq. 2): T_i = Rz(theta_i) Tz(b_i) Tx(a_i) Rx(alpha_i).
Everything is batched over the leading axes of q (..., 6) [rad].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def link_transforms(q: Array, a: Array, b: Array, alpha: Array) -> Array:
    """T_i(theta_i) of eq. 2 for every joint: q (..., n) [rad] -> (..., n, 4, 4)."""
    ct, st = np.cos(q), np.sin(q)
    ca, sa = np.cos(alpha), np.sin(alpha)
    t = np.zeros((*q.shape, 4, 4))
    t[..., 0, 0], t[..., 0, 1], t[..., 0, 2], t[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    t[..., 1, 0], t[..., 1, 1], t[..., 1, 2], t[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    t[..., 2, 1], t[..., 2, 2], t[..., 2, 3] = sa, ca, b
    t[..., 3, 3] = 1.0
    return t


def chain_frames(q: Array, a: Array, b: Array, alpha: Array) -> Array:
    """Frames 0..n in the base frame (eq. 1): q (..., n) -> (..., n + 1, 4, 4); frame 0 = identity."""
    links = link_transforms(q, a, b, alpha)
    n = q.shape[-1]
    frames = np.empty((*q.shape[:-1], n + 1, 4, 4))
    frames[..., 0, :, :] = np.eye(4)
    for i in range(n):
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ links[..., i, :, :]
    return frames


def jacobian_from_frames(frames: Array) -> Array:
    """Geometric Jacobian of eq. 12 from frames (..., n + 1, 4, 4) -> (..., 6, n).

    Column i is [e_i; e_i x (p_e - o_{i-1})]: rows [angular; linear], e_i = z axis of frame i-1.
    """
    axes = frames[..., :-1, :3, 2]  # (..., n, 3)
    arms = frames[..., -1:, :3, 3] - frames[..., :-1, :3, 3]
    return np.swapaxes(np.concatenate([axes, np.cross(axes, arms)], axis=-1), -1, -2)
