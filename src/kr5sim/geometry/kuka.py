"""KUKA's conventions at the edges: axis values A1..A6 and X, Y, Z, A, B, C, batched over leading axes.

Axis values A1..A6 [deg] are KUKA's joint angles; kr5sim's DH angles theta1..6 [rad] differ in sign
and in A3's zero: theta = (-A1, -A2, 90 deg - A3, -A4, -A5, -A6), so KUKA's home A = (0, -90, 90, 0,
0, 0) is theta = (0, 90, 0, 0, 0, 0) deg. Orientations are KUKA's A, B, C [deg]: rotations about Z,
then the new Y, then the new X, R = Rz(A) Ry(B) Rx(C). A KUKA pose is [X, Y, Z, A, B, C] in mm and
degrees; here it is the pose's own frame (kr5sim's TCP as `KR5.fk` returns it) in the base frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError
from kr5sim.geometry.arrays import as_array, check_rotation
from kr5sim.geometry.rotations import make_pose

Array = NDArray[np.float64]

# theta_i = SIGNS_i * A_i + OFFSETS_i (A in rad): KUKA's axes turn the other way round but for A3's
# zero, which lies 90 deg from DH frame 3's (KUKA's A3 = 0 has the forearm continuing the upper arm).
AXIS_SIGNS = np.array([-1.0, -1.0, -1.0, -1.0, -1.0, -1.0])
AXIS_OFFSETS_DEG = np.array([0.0, 0.0, 90.0, 0.0, 0.0, 0.0])

# Below this cos(B) (B within ~1e-12 rad of +-90 deg) A and C are not separable: C is then 0 and the
# whole turn about Z is reported in A (A - C at B = +90 deg, A + C at B = -90 deg).
ABC_SINGULAR_COS = 1e-12


def kuka_axes_to_theta(axes: ArrayLike) -> Array:
    """KUKA axis values A1..A6 (..., 6) [deg] -> DH angles theta1..6 (..., 6) [rad].

    Args:
        axes: KUKA axis values A1..A6 (..., 6) [deg]

    Returns:
        DH angles theta1..6 (..., 6) [rad].
    """
    a = as_array(axes, (6,), "KUKA axis values A1..A6 [deg]")
    out: Array = np.radians(AXIS_SIGNS * a + AXIS_OFFSETS_DEG)
    return out


def theta_to_kuka_axes(theta: ArrayLike) -> Array:
    """DH angles theta1..6 (..., 6) [rad] -> KUKA axis values A1..A6 (..., 6) [deg].

    Args:
        theta: DH angles theta1..6 (..., 6) [rad]

    Returns:
        KUKA axis values A1..A6 (..., 6) [deg].
    """
    q = as_array(theta, (6,), "joint angles theta1..6 [rad]")
    out: Array = AXIS_SIGNS * (np.degrees(q) - AXIS_OFFSETS_DEG) + 0.0  # + 0.0: no -0.0
    return out


def abc_to_matrix(abc: ArrayLike) -> Array:
    """KUKA angles A, B, C (..., 3) [deg] -> rotation matrices (..., 3, 3), R = Rz(A) Ry(B) Rx(C).

    Args:
        abc: KUKA angles A, B, C (..., 3) [deg]

    Returns:
        Rotation matrices (..., 3, 3).
    """
    angles = np.radians(as_array(abc, (3,), "KUKA angles A, B, C [deg]"))
    c, s = np.cos(angles), np.sin(angles)
    ca, cb, cc = c[..., 0], c[..., 1], c[..., 2]
    sa, sb, sc = s[..., 0], s[..., 1], s[..., 2]
    rows = [
        [ca * cb, ca * sb * sc - sa * cc, ca * sb * cc + sa * sc],
        [sa * cb, sa * sb * sc + ca * cc, sa * sb * cc - ca * sc],
        [-sb, cb * sc, cb * cc],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def matrix_to_abc(rot: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) -> KUKA angles A, B, C (..., 3) [deg], R = Rz(A) Ry(B) Rx(C).

    A and C in (-180, 180], B in [-90, 90]. At B = +-90 deg (cos B < 1e-12) C is set to 0 and A
    carries the whole turn about Z. A is read first; B and C then come from Rz(-A) R = Ry(B) Rx(C),
    so the angles reproduce R to rounding however close B is to +-90 deg.

    Args:
        rot: rotation matrices (..., 3, 3)

    Returns:
        KUKA angles A, B, C (..., 3) [deg].

    Raises:
        InputError: `rot` is not a rotation.
    """
    r = check_rotation(as_array(rot, (3, 3), "rotation matrix"), "rotation matrix")
    cos_b = np.hypot(r[..., 0, 0], r[..., 1, 0])
    singular = cos_b < ABC_SINGULAR_COS
    a = np.where(
        singular,
        np.arctan2(-r[..., 0, 1], r[..., 1, 1]),  # R = Rz(A) Ry(+-90 deg): R01 = -sin A, R11 = cos A
        np.arctan2(r[..., 1, 0], r[..., 0, 0]),
    )
    ca, sa = np.cos(a), np.sin(a)
    m00 = ca * r[..., 0, 0] + sa * r[..., 1, 0]  # Rz(-A) R: rows 0 and 1 turned back by A
    m11 = -sa * r[..., 0, 1] + ca * r[..., 1, 1]
    m12 = -sa * r[..., 0, 2] + ca * r[..., 1, 2]
    b = np.arctan2(-r[..., 2, 0], m00)
    c = np.where(singular, 0.0, np.arctan2(-m12, m11))
    out: Array = _half_open(np.degrees(np.stack([a, b, c], axis=-1)))
    return out


def _half_open(deg: Array) -> Array:
    """Angles [deg] with -180 read as +180 (the range (-180, 180]); no -0.0."""
    out: Array = np.where(deg <= -180.0, deg + 360.0, deg) + 0.0
    return out


def kuka_to_pose(xyzabc: ArrayLike) -> Array:
    """KUKA poses [X, Y, Z, A, B, C] (..., 6) [mm, deg] -> homogeneous poses (..., 4, 4) [m].

    Args:
        xyzabc: KUKA poses [X, Y, Z, A, B, C] (..., 6) [mm, deg]

    Returns:
        Homogeneous poses (..., 4, 4) [m].
    """
    v = as_array(xyzabc, (6,), "KUKA pose [X, Y, Z, A, B, C] [mm, deg]")
    return make_pose(v[..., :3] * 1e-3, abc_to_matrix(v[..., 3:]))


def pose_to_kuka(pose: ArrayLike) -> Array:
    """Homogeneous poses (..., 4, 4) [m] -> KUKA poses [X, Y, Z, A, B, C] (..., 6) [mm, deg].

    Args:
        pose: homogeneous poses (..., 4, 4) [m]

    Returns:
        KUKA poses [X, Y, Z, A, B, C] (..., 6) [mm, deg].

    Raises:
        InputError: the last row is not (0, 0, 0, 1), or the rotation is not one.
    """
    t = as_array(pose, (4, 4), "pose")
    if not np.allclose(t[..., 3, :], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=1e-12):
        raise InputError("pose must be homogeneous: its last row must be (0, 0, 0, 1)")
    return np.concatenate([t[..., :3, 3] * 1e3 + 0.0, matrix_to_abc(t[..., :3, :3])], axis=-1)
