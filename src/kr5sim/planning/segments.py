"""Path segments: straight lines and circular arcs, each parameterised by the distance s [m] its tool
point travels. `evaluate(s)` gives, at s, the pose and its derivatives with respect to s: the unit
tangent dp/ds and the angular rate per metre dw/ds [rad/m], both in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import real
from kr5sim.errors import InputError
from kr5sim.geometry import make_pose, matrix_to_rotvec, rotvec_to_matrix

Array = NDArray[np.float64]

LENGTH_TOL = 1e-9  # [m] shorter than this is a zero-length line
ON_CIRCLE_TOL = 1e-6  # [m] how far the start point may be off the circle (or its plane)


def _finite(value: ArrayLike, shape: tuple[int, ...], name: str) -> Array:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be numbers of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} contains NaN or inf: {arr.tolist()}")
    return arr


def _pose(value: ArrayLike, name: str) -> Array:
    pose = _finite(value, (4, 4), name)
    rot = pose[:3, :3]
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
        raise InputError(f"{name}: the rotation part is not a rotation matrix")
    return pose


@dataclass(frozen=True)
class Line:
    """Straight line from pose `start` to pose `end` (4, 4): position linear, orientation by slerp.

    Attributes:
        start: (4, 4) start pose [m].
        end: (4, 4) end pose [m].
    """

    start: Array
    end: Array
    _local: Array = field(init=False, repr=False)  # the turn R0^T R1 as a rotation vector [rad]

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _pose(self.start, "line start pose"))
        object.__setattr__(self, "end", _pose(self.end, "line end pose"))
        if self.length < LENGTH_TOL:
            raise InputError(
                f"zero-length line: start and end positions coincide at {self.start[:3, 3].tolist()} m; "
                "a line must move the tool point (a pure reorientation is not a line)"
            )
        r0, r1 = self.start[:3, :3], self.end[:3, :3]
        object.__setattr__(self, "_local", matrix_to_rotvec(r0.T @ r1))

    @property
    def length(self) -> float:
        """Distance travelled [m]."""
        return float(np.linalg.norm(self.end[:3, 3] - self.start[:3, 3]))

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        """Poses (n, 4, 4), tangents dp/ds (n, 3) and angular rates dw/ds (n, 3) [rad/m] at s (n,) [m].

        Args:
            s: distances from the start (n,) [m]
        """
        u = s / self.length
        p0, p1 = self.start[:3, 3], self.end[:3, 3]
        r0 = self.start[:3, :3]
        poses = make_pose(p0 + u[:, None] * (p1 - p0), _turned(r0, self._local, u))
        tangent = np.broadcast_to((p1 - p0) / self.length, (len(s), 3))
        # R(u) = R0 exp(u w_local): the world angular rate R0 w_local is constant along the line
        rate = np.broadcast_to(r0 @ self._local / self.length, (len(s), 3))
        return poses, tangent, rate


@dataclass(frozen=True)
class Circle:
    """Circular arc about `normal` through the start pose's position (right-handed about the normal).

    Args:
        center: (3,) centre [m].
        radius: [m], > 0; the start position must lie on the circle, in its plane.
        normal: (3,) axis (any length > 0); the arc runs counter-clockwise seen from its tip.
        start: (4, 4) start pose: position on the circle, and the orientation at the start.
        sweep: arc angle [rad], one full turn by default; negative runs clockwise.
        end_rotation: (3, 3) orientation at the end, reached by slerp; None keeps the start's.
    """

    center: Array
    radius: float
    normal: Array
    start: Array
    sweep: float = 2.0 * np.pi
    end_rotation: Array | None = None
    _u: Array = field(init=False, repr=False)
    _v: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        center = _finite(self.center, (3,), "circle centre")
        normal = _finite(self.normal, (3,), "circle normal")
        start = _pose(self.start, "circle start pose")
        radius, sweep = real(self.radius, "radius"), real(self.sweep, "sweep")
        if not np.isfinite(radius) or radius <= 0:
            raise InputError(f"circle radius must be > 0 m, got {radius}")
        if radius < 10 * ON_CIRCLE_TOL:
            raise InputError(
                f"circle radius {radius} m is below {10 * ON_CIRCLE_TOL:g} m, too small to trace"
            )
        if not np.isfinite(sweep) or sweep == 0:
            raise InputError(f"circle sweep must be a non-zero finite angle, got {sweep} rad")
        if np.linalg.norm(normal) < 1e-12:
            raise InputError("circle normal is the zero vector; give the axis the circle turns about")
        n = normal / np.linalg.norm(normal)
        offset = start[:3, 3] - center
        height, dist = float(offset @ n), float(np.linalg.norm(offset - (offset @ n) * n))
        if abs(height) > ON_CIRCLE_TOL or abs(dist - radius) > ON_CIRCLE_TOL:
            raise InputError(
                f"circle start point {start[:3, 3].tolist()} m is not on the circle (centre "
                f"{center.tolist()} m, radius {radius} m): it is {dist:.6g} m from the axis and "
                f"{height:.3g} m off the circle's plane"
            )
        end_rotation = None
        if self.end_rotation is not None:
            end_rotation = _pose(make_pose(np.zeros(3), self.end_rotation), "circle end orientation")[:3, :3]
        u = (offset - height * n) / dist
        for name, value in [
            ("center", center),
            ("radius", radius),
            ("normal", n),
            ("start", start),
            ("sweep", sweep),
            ("end_rotation", end_rotation),
            ("_u", u),
            ("_v", np.cross(n, u)),
        ]:
            object.__setattr__(self, name, value)

    @property
    def length(self) -> float:
        """Arc length [m]."""
        return abs(self.sweep) * self.radius

    @property
    def end(self) -> Array:
        """The pose at the end of the arc (4, 4)."""
        poses, _, _ = self.evaluate(np.array([self.length]))
        end: Array = poses[0]
        return end

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        """Poses (n, 4, 4), tangents dp/ds (n, 3) and angular rates dw/ds (n, 3) [rad/m] at s (n,) [m].

        Args:
            s: distances along the arc (n,) [m]
        """
        sign = np.sign(self.sweep)
        phi = sign * s / self.radius
        c, si = np.cos(phi)[:, None], np.sin(phi)[:, None]
        position = self.center + self.radius * (c * self._u + si * self._v)
        tangent = sign * (-si * self._u + c * self._v)
        r0 = self.start[:3, :3]
        if self.end_rotation is None:
            rotation = np.broadcast_to(r0, (len(s), 3, 3))
            rate = np.zeros((len(s), 3))
        else:
            local = matrix_to_rotvec(r0.T @ self.end_rotation)
            rotation = _turned(r0, local, s / self.length)
            rate = np.broadcast_to(r0 @ local / self.length, (len(s), 3))
        return make_pose(position, rotation), tangent, rate


def _turned(r0: Array, local: Array, u: Array) -> Array:
    """Slerp from r0 by the fractions u (n,) of the turn `local` (a rotation vector in r0's frame):
    R(u) = r0 exp(u local), (n, 3, 3); no turn at all is r0 itself, exactly."""
    if not local.any():
        same: Array = np.broadcast_to(r0, (len(u), 3, 3)).copy()
        return same
    out: Array = r0 @ rotvec_to_matrix(u[:, None] * local)
    return out


Segment = Line | Circle
"""A path segment's type: a `Line` or a `Circle` (a `CartesianPath` takes `PTP` moves too)."""
