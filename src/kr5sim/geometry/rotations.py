"""Rotation and pose helpers, batched over leading axes.

Conventions: ZYZ Euler angles R = Rz(phi) Ry(theta) Rz(psi) [rad]; quaternions (w, x, y, z) as in
MuJoCo; poses are homogeneous (..., 4, 4) matrices; the paper's pose vector is
[X, Y, Z, phi, theta, psi] in metres and radians.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError
from kr5sim.geometry.arrays import as_array

Array = NDArray[np.float64]

# Below this sin(theta) the ZYZ angles phi and psi are not separable; all of the turn about z is
# then reported in psi and phi = 0, so Rz(pi) reads back as the paper's (0, 0, pi).
ZYZ_SINGULAR_SIN = 1e-12


def zyz_to_matrix(zyz: ArrayLike) -> Array:
    """ZYZ Euler angles (..., 3) [rad] -> rotation matrices (..., 3, 3).

    Args:
        zyz: ZYZ Euler angles (phi, theta, psi) (..., 3) [rad]

    Returns:
        Rotation matrices (..., 3, 3).
    """
    a = as_array(zyz, (3,), "ZYZ angles")
    c, s = np.cos(a), np.sin(a)
    c1, c2, c3 = c[..., 0], c[..., 1], c[..., 2]
    s1, s2, s3 = s[..., 0], s[..., 1], s[..., 2]
    rows = [
        [c1 * c2 * c3 - s1 * s3, -c1 * c2 * s3 - s1 * c3, c1 * s2],
        [s1 * c2 * c3 + c1 * s3, -s1 * c2 * s3 + c1 * c3, s1 * s2],
        [-s2 * c3, s2 * s3, c2],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def matrix_to_zyz(rot: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) -> ZYZ angles (..., 3) [rad], theta in [0, pi].

    phi, psi in (-pi, pi]. At theta = 0 or pi (sin theta < 1e-12) phi is set to 0 and the whole
    turn about z goes to psi.

    Args:
        rot: rotation matrices (..., 3, 3)

    Returns:
        ZYZ angles (phi, theta, psi) (..., 3) [rad].
    """
    r = as_array(rot, (3, 3), "rotation matrix")
    sin_theta = np.hypot(r[..., 0, 2], r[..., 1, 2])
    theta = np.arctan2(sin_theta, r[..., 2, 2])
    phi = np.arctan2(r[..., 1, 2], r[..., 0, 2])
    psi = np.arctan2(r[..., 2, 1], -r[..., 2, 0])
    singular = sin_theta < ZYZ_SINGULAR_SIN
    up = r[..., 2, 2] > 0  # theta = 0: R = Rz(phi + psi); theta = pi: R00 = -cos(psi - phi)
    psi_up = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    psi_down = np.arctan2(r[..., 0, 1], -r[..., 0, 0])
    psi = np.where(singular, np.where(up, psi_up, psi_down), psi)
    phi = np.where(singular, 0.0, phi)
    theta = np.where(singular, np.where(up, 0.0, np.pi), theta)
    return np.stack([phi, theta, psi], axis=-1)


def quat_to_matrix(quat: ArrayLike) -> Array:
    """Quaternions (..., 4) as (w, x, y, z), normalised here -> rotation matrices (..., 3, 3).

    Args:
        quat: quaternions (w, x, y, z) (..., 4), any non-zero norm

    Returns:
        Rotation matrices (..., 3, 3).

    Raises:
        InputError: a quaternion of zero norm.
    """
    q = as_array(quat, (4,), "quaternion")
    q = q / np.maximum(np.abs(q).max(axis=-1, keepdims=True), 1e-300)  # scaled first: no overflow
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if (norm < 1e-12).any():
        raise InputError("quaternion has zero norm")
    w, x, y, z = np.moveaxis(q / norm, -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def matrix_to_quat(rot: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) (w, x, y, z) with w >= 0.

    Args:
        rot: rotation matrices (..., 3, 3)

    Returns:
        Unit quaternions (w, x, y, z) (..., 4), w >= 0.
    """
    r = as_array(rot, (3, 3), "rotation matrix")
    # Largest of 4w^2, 4x^2, 4y^2, 4z^2 picks the well-conditioned formula (Shepperd's method).
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    cand = np.stack(
        [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22],
        axis=-1,
    )
    k = np.argmax(cand, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], -1)[..., 0], 1e-300))
    d21, d02, d10 = (
        r[..., 2, 1] - r[..., 1, 2],
        r[..., 0, 2] - r[..., 2, 0],
        r[..., 1, 0] - r[..., 0, 1],
    )
    s01, s02, s12 = (
        r[..., 0, 1] + r[..., 1, 0],
        r[..., 0, 2] + r[..., 2, 0],
        r[..., 1, 2] + r[..., 2, 1],
    )
    options = np.stack(
        [
            np.stack([s * s, d21, d02, d10], -1),
            np.stack([d21, s * s, s01, s02], -1),
            np.stack([d02, s01, s * s, s12], -1),
            np.stack([d10, s02, s12, s * s], -1),
        ],
        axis=-2,
    )
    quat = np.take_along_axis(options, k[..., None, None], -2)[..., 0, :] / (2 * s[..., None])
    quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    out: Array = np.where(quat[..., :1] < 0, -quat, quat)
    return out


def rotation_angle(rot_a: ArrayLike, rot_b: ArrayLike) -> Array:
    """Angle [rad] of the rotation taking `rot_a` to `rot_b`, (..., 3, 3) each; exact near 0.

    Args:
        rot_a: rotation matrices (..., 3, 3)
        rot_b: rotation matrices (..., 3, 3), broadcast against `rot_a`

    Returns:
        The angles (...,) [rad], in [0, pi].
    """
    rel = np.swapaxes(np.asarray(rot_a, dtype=np.float64), -1, -2) @ np.asarray(rot_b, np.float64)
    vee = np.stack(
        [
            rel[..., 2, 1] - rel[..., 1, 2],
            rel[..., 0, 2] - rel[..., 2, 0],
            rel[..., 1, 0] - rel[..., 0, 1],
        ],
        axis=-1,
    )
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    angle: Array = np.arctan2(np.linalg.norm(vee, axis=-1) / 2.0, cos)
    return angle


def quat_angle(quat_a: ArrayLike, quat_b: ArrayLike) -> Array:
    """Angle [rad] of the rotation between unit quaternions (..., 4) (w, x, y, z); exact near 0.

    Args:
        quat_a: unit quaternions (w, x, y, z) (..., 4)
        quat_b: unit quaternions (..., 4), broadcast against `quat_a`

    Returns:
        The angles (...,) [rad], in [0, pi].
    """
    a, b = np.asarray(quat_a, dtype=np.float64), np.asarray(quat_b, dtype=np.float64)
    w = np.sum(a * b, axis=-1)  # real part of conj(a) b
    vec = a[..., :1] * b[..., 1:] - b[..., :1] * a[..., 1:] - np.cross(a[..., 1:], b[..., 1:])
    angle: Array = 2.0 * np.arctan2(np.linalg.norm(vec, axis=-1), np.abs(w))
    return angle


def make_pose(position: ArrayLike, rotation: ArrayLike) -> Array:
    """Position (..., 3) [m] and rotation matrix (..., 3, 3) -> homogeneous pose (..., 4, 4).

    Args:
        position: positions (..., 3) [m]
        rotation: rotation matrices (..., 3, 3), broadcast against `position`

    Returns:
        Homogeneous poses (..., 4, 4) [m].

    Raises:
        InputError: wrong shapes, NaN/inf, or shapes that do not broadcast.
    """
    p = as_array(position, (3,), "position")
    r = as_array(rotation, (3, 3), "rotation matrix")
    try:
        shape = np.broadcast_shapes(p.shape[:-1], r.shape[:-2])
    except ValueError:
        raise InputError(f"positions {p.shape} and rotations {r.shape} do not broadcast") from None
    pose = np.zeros((*shape, 4, 4))
    pose[..., :3, :3] = r
    pose[..., :3, 3] = p
    pose[..., 3, 3] = 1.0
    return pose


def vector_to_pose(vec: ArrayLike) -> Array:
    """The paper's pose vector [X, Y, Z, phi, theta, psi] (..., 6) [m, rad] -> pose (..., 4, 4).

    Args:
        vec: pose vectors [X, Y, Z, phi, theta, psi] (..., 6) [m, rad]

    Returns:
        Homogeneous poses (..., 4, 4) [m].
    """
    v = as_array(vec, (6,), "pose vector [X, Y, Z, phi, theta, psi]")
    return make_pose(v[..., :3], zyz_to_matrix(v[..., 3:]))


def pose_to_vector(pose: ArrayLike) -> Array:
    """Pose (..., 4, 4) -> the paper's [X, Y, Z, phi, theta, psi] (..., 6) [m, rad].

    Args:
        pose: homogeneous poses (..., 4, 4) [m]

    Returns:
        Pose vectors [X, Y, Z, phi, theta, psi] (..., 6) [m, rad].
    """
    t = as_array(pose, (4, 4), "pose")
    return np.concatenate([t[..., :3, 3], matrix_to_zyz(t[..., :3, :3])], axis=-1)


def _skew(v: Array) -> Array:
    """(..., 3) -> cross-product matrices (..., 3, 3)."""
    zero = np.zeros(v.shape[:-1])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2
    )


def rotvec_to_matrix(rotvec: ArrayLike) -> Array:
    """Rotation vectors (axis times angle) (..., 3) [rad] -> rotation matrices (..., 3, 3) (Rodrigues).

    Args:
        rotvec: rotation vectors (..., 3) [rad]

    Returns:
        Rotation matrices (..., 3, 3).
    """
    v = as_array(rotvec, (3,), "rotation vector")
    angle = np.linalg.norm(v, axis=-1)[..., None, None]
    small = angle < 1e-6
    safe = np.where(small, 1.0, angle)
    # sin(a)/a and (1 - cos(a))/a^2, with their series below 1e-6 rad
    s = np.where(small, 1.0 - angle**2 / 6.0, np.sin(safe) / safe)
    c = np.where(small, 0.5 - angle**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = _skew(v)
    out: Array = np.eye(3) + s * k + c * (k @ k)
    return out


def matrix_to_rotvec(rot: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) -> rotation vectors (..., 3) [rad], angle in [0, pi].

    Args:
        rot: rotation matrices (..., 3, 3)

    Returns:
        Rotation vectors (..., 3) [rad].
    """
    quat = matrix_to_quat(rot)
    w, vec = quat[..., :1], quat[..., 1:]
    n = np.linalg.norm(vec, axis=-1, keepdims=True)
    small = n < 1e-12
    scale = np.where(small, 2.0 / np.maximum(w, 1e-300), 2.0 * np.arctan2(n, w) / np.where(small, 1.0, n))
    out: Array = scale * vec
    return out


def slerp(rot_a: ArrayLike, rot_b: ArrayLike, u: ArrayLike) -> Array:
    """Rotations from `rot_a` (u = 0) to `rot_b` (u = 1) along the shortest great arc: (..., 3, 3).

    R(u) = R_a exp(u log(R_a^T R_b)); `u` (...,) broadcasts against the rotations.

    Args:
        rot_a: start rotations (..., 3, 3)
        rot_b: end rotations (..., 3, 3)
        u: fractions of the way (...,) [-], 0 at `rot_a`, 1 at `rot_b`
    """
    ra = as_array(rot_a, (3, 3), "start rotation")
    rb = as_array(rot_b, (3, 3), "end rotation")
    u = np.asarray(u, dtype=np.float64)
    if ra.ndim == 2 and np.array_equal(ra, rb):  # constant orientation: nothing to interpolate
        same: Array = np.broadcast_to(ra, (*u.shape, 3, 3)).copy()
        return same
    local = matrix_to_rotvec(np.swapaxes(ra, -1, -2) @ rb)
    out: Array = ra @ rotvec_to_matrix(np.asarray(u, dtype=np.float64)[..., None] * local)
    return out


def pose_error(desired: ArrayLike, actual: ArrayLike) -> Array:
    """Pose error (..., 6) in the base frame, rows [angular; linear] like the Jacobian's.

    Angular: the rotation vector of R_d R_a^T [rad]; linear: p_d - p_a [m]. Poses (..., 4, 4).

    Args:
        desired: desired poses (..., 4, 4) [m]
        actual: actual poses (..., 4, 4) [m]

    Returns:
        [angular [rad]; linear [m]] (..., 6).
    """
    d = as_array(desired, (4, 4), "desired pose")
    a = as_array(actual, (4, 4), "actual pose")
    ang = matrix_to_rotvec(d[..., :3, :3] @ np.swapaxes(a[..., :3, :3], -1, -2))
    return np.concatenate([ang, d[..., :3, 3] - a[..., :3, 3]], axis=-1)


def describe_pose(pose: ArrayLike) -> str:
    """'position (x, y, z) m, ZYZ (phi, theta, psi) deg' of a (4, 4) pose, for messages; '?' if it is
    not a pose.

    Args:
        pose: a homogeneous pose (4, 4) [m]
    """
    try:
        vec = pose_to_vector(pose)
    except (InputError, TypeError, ValueError):
        return "?"
    xyz = ", ".join(f"{v:.4f}" for v in vec[:3])
    zyz = ", ".join(f"{v:.2f}" for v in np.degrees(vec[3:]))
    return f"position ({xyz}) m, ZYZ ({zyz}) deg"
