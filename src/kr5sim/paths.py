"""Cartesian paths (straight lines and circles, chained) and their sampling in steps or in time.

A path is parameterised by the distance s its tool point travels [m]. Each segment gives, at s, the
pose and its derivatives with respect to s: the unit tangent dp/ds and the angular rate per metre
dw/ds [rad/m], in the base frame. Sampling turns s into time with a velocity profile:

- `constant`: the paper's constant Cartesian speed, `speed` [m/s] along the whole path;
- `trapezoid`: each segment starts and ends at rest, accelerating at `accel` [m/s^2] up to `speed`
  (a triangle when the segment is too short to reach it), as industrial LIN/CIRC moves do.

`sample(path, steps=N)` gives the paper's N equal steps (N + 1 samples, times from the profile);
`sample(path, rate=HZ)` gives samples at t = k / HZ while t < duration, then one at the end itself
(so the last interval may be shorter: the path ends between two ticks of the control clock).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError
from kr5sim.rotations import as_array, make_pose, matrix_to_rotvec, rotation_angle, slerp

Array = NDArray[np.float64]

LENGTH_TOL = 1e-9  # [m] shorter than this is a zero-length line
MAX_SAMPLES = 1_000_000  # more samples than this is a mistake (a 1 kHz clock for 16 minutes)
ON_CIRCLE_TOL = 1e-6  # [m] how far the start point may be off the circle (or its plane)


def _finite(value: ArrayLike, shape: tuple[int, ...], name: str) -> Array:
    arr = np.asarray(value, dtype=np.float64)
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
    """Straight line from pose `start` to pose `end` (4, 4): position linear, orientation by slerp."""

    start: Array
    end: Array

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _pose(self.start, "line start pose"))
        object.__setattr__(self, "end", _pose(self.end, "line end pose"))
        if self.length < LENGTH_TOL:
            raise InputError(
                f"zero-length line: start and end positions coincide at {self.start[:3, 3].tolist()} m; "
                "a line must move the tool point (a pure reorientation is not a line)"
            )

    @property
    def length(self) -> float:
        """Distance travelled [m]."""
        return float(np.linalg.norm(self.end[:3, 3] - self.start[:3, 3]))

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        """Poses (n, 4, 4), tangents dp/ds (n, 3) and angular rates dw/ds (n, 3) [rad/m] at s (n,) [m]."""
        u = s / self.length
        p0, p1 = self.start[:3, 3], self.end[:3, 3]
        r0, r1 = self.start[:3, :3], self.end[:3, :3]
        poses = make_pose(p0 + u[:, None] * (p1 - p0), slerp(r0, r1, u))
        tangent = np.broadcast_to((p1 - p0) / self.length, (len(s), 3))
        # R(u) = R0 exp(u w_local): the world angular rate R0 w_local is constant along the line
        rate = np.broadcast_to(r0 @ matrix_to_rotvec(r0.T @ r1) / self.length, (len(s), 3))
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
        radius, sweep = float(self.radius), float(self.sweep)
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
        """Poses (n, 4, 4), tangents dp/ds (n, 3) and angular rates dw/ds (n, 3) [rad/m] at s (n,) [m]."""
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
            rotation = slerp(r0, self.end_rotation, s / self.length)
            local = matrix_to_rotvec(r0.T @ self.end_rotation)
            rate = np.broadcast_to(r0 @ local / self.length, (len(s), 3))
        return make_pose(position, rotation), tangent, rate


Segment = Line | Circle


def _per_segment(values: ArrayLike, n: int, name: str) -> Array:
    """One number per segment (a single number is used for all)."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers, one per segment, got {values!r}") from None
    if arr.ndim > 1 or arr.size not in (1, n):
        raise InputError(f"{name} must give 1 or {n} numbers (one per segment), got {arr.size}")
    out: Array = np.broadcast_to(arr.reshape(-1), (n,)).copy()
    return out


@dataclass(frozen=True)
class Path:
    """Segments travelled one after the other; each must start where the previous one ends.

    Attributes:
        segments: the lines and circles, in order.
        speeds: (n_segments,) Cartesian speed on each segment [m/s].
        accels: (n_segments,) acceleration limit [m/s^2], or None for the constant-speed profile.
        name: shown in reports.
    """

    segments: tuple[Segment, ...]
    speeds: Array
    accels: Array | None = None
    name: str = "path"

    def __post_init__(self) -> None:
        if not self.segments:
            raise InputError("a path needs at least one line or circle")
        n = len(self.segments)
        speeds = _per_segment(self.speeds, n, "speeds")
        if not (np.isfinite(speeds).all() and (speeds > 0).all()):
            raise InputError(f"Cartesian speed must be > 0 m/s, got {speeds.tolist()}")
        object.__setattr__(self, "speeds", speeds)
        if self.accels is not None:
            accels = _per_segment(self.accels, n, "accels")
            if not (np.isfinite(accels).all() and (accels > 0).all()):
                raise InputError(f"Cartesian acceleration must be > 0 m/s^2, got {accels.tolist()}")
            object.__setattr__(self, "accels", accels)
        for k in range(1, n):
            prev_end, start = self.segments[k - 1].end, self.segments[k].start
            gap = float(np.linalg.norm(prev_end[:3, 3] - start[:3, 3]))
            turn = float(rotation_angle(prev_end[:3, :3], start[:3, :3]))
            if gap > ON_CIRCLE_TOL or turn > 1e-6:
                raise InputError(
                    f"segment {k} does not start where segment {k - 1} ends "
                    f"(gap {gap:.3g} m, {np.degrees(turn):.3g} deg)"
                )

    @property
    def lengths(self) -> Array:
        """(n_segments,) segment lengths [m]."""
        return np.array([seg.length for seg in self.segments])

    @property
    def length(self) -> float:
        """Total distance travelled [m]."""
        return float(self.lengths.sum())

    @property
    def durations(self) -> Array:
        """(n_segments,) time to travel each segment under the profile [s]."""
        lengths = self.lengths
        if self.accels is None:
            out: Array = lengths / self.speeds
            return out
        peak = np.minimum(self.speeds, np.sqrt(lengths * self.accels))  # triangle if too short
        return peak / self.accels + lengths / peak

    @property
    def duration(self) -> float:
        """Total travel time [s]."""
        return float(self.durations.sum())

    def timing(self, t: Array) -> tuple[Array, Array]:
        """Distance s [m] and speed ds/dt [m/s] at times t (n,) [s]; before 0 and after the end the
        path is at rest at its start and end."""
        moving = (t >= 0.0) & (t <= self.duration)
        s, speed = self._timing(np.clip(t, 0.0, self.duration))
        return s, np.where(moving, speed, 0.0)

    def _timing(self, t: Array) -> tuple[Array, Array]:
        starts = np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])
        seg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.segments) - 1)
        tau = t - starts[seg]
        offset = np.concatenate([[0.0], np.cumsum(self.lengths)[:-1]])[seg]
        if self.accels is None:
            return offset + self.speeds[seg] * tau, self.speeds[seg].copy()
        a, length, total = self.accels[seg], self.lengths[seg], self.durations[seg]
        peak = np.minimum(self.speeds[seg], np.sqrt(length * a))
        ramp = peak / a
        tau = np.minimum(tau, total)
        rest = total - tau
        s = np.where(
            tau < ramp,
            0.5 * a * tau**2,
            np.where(rest < ramp, length - 0.5 * a * rest**2, 0.5 * a * ramp**2 + peak * (tau - ramp)),
        )
        speed = np.where(tau < ramp, a * tau, np.where(rest < ramp, a * rest, peak))
        return offset + s, speed

    def time_at(self, s: Array) -> Array:
        """Inverse of `timing`: the time [s] the profile reaches distance s (n,) [m]."""
        s = np.clip(s, 0.0, self.length)
        offsets = np.concatenate([[0.0], np.cumsum(self.lengths)])
        seg = np.clip(np.searchsorted(offsets, s, side="right") - 1, 0, len(self.segments) - 1)
        sigma = s - offsets[seg]
        start = np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])[seg]
        if self.accels is None:
            out: Array = start + sigma / self.speeds[seg]
            return out
        a, length, total = self.accels[seg], self.lengths[seg], self.durations[seg]
        peak = np.minimum(self.speeds[seg], np.sqrt(length * a))
        ramp_len = 0.5 * peak**2 / a
        tau = np.where(
            sigma < ramp_len,
            np.sqrt(2.0 * sigma / a),
            np.where(
                sigma > length - ramp_len,
                total - np.sqrt(np.maximum(2.0 * (length - sigma) / a, 0.0)),
                peak / a + (sigma - ramp_len) / peak,
            ),
        )
        out = start + tau
        return out

    def evaluate(self, s: Array) -> tuple[Array, Array, Array, NDArray[np.int_]]:
        """Poses, tangents, angular rates per metre and segment index at distances s (n,) [m]."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        offsets = np.concatenate([[0.0], np.cumsum(self.lengths)])
        seg = np.clip(np.searchsorted(offsets, s, side="right") - 1, 0, len(self.segments) - 1)
        poses, tangent, rate = np.empty((len(s), 4, 4)), np.empty((len(s), 3)), np.empty((len(s), 3))
        for k, segment in enumerate(self.segments):
            mask = seg == k
            if mask.any():
                poses[mask], tangent[mask], rate[mask] = segment.evaluate(s[mask] - offsets[k])
        return poses, tangent, rate, seg


@dataclass(frozen=True)
class Samples:
    """Path samples: what the planners follow.

    Attributes:
        t: (N,) time [s].
        s: (N,) distance along the path [m].
        pose: (N, 4, 4) desired poses [m].
        velocity: (N, 6) desired twist [angular rad/s; linear m/s] in the base frame (Jacobian rows).
        segment: (N,) index of the path segment each sample lies on.
    """

    t: Array
    s: Array
    pose: Array
    velocity: Array
    segment: NDArray[np.int_]

    def __len__(self) -> int:
        return len(self.t)

    @property
    def steps(self) -> int:
        """Number of steps between samples (N - 1)."""
        return len(self.t) - 1


def sample(path: Path, steps: int | None = None, rate: float | None = None) -> Samples:
    """Sample `path` in `steps` equal steps of distance, or in time at `rate` [Hz]; give exactly one.

    Steps: N + 1 samples at s = k L / N, timed by the path's profile. Rate: samples at t = k / rate
    while t < duration, then the end (so the last interval may be shorter).
    """
    if (steps is None) == (rate is None):
        raise InputError("give either steps (equal steps along the path) or rate (samples per second)")
    if steps is not None:
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
            raise InputError(f"steps must be a whole number >= 1, got {steps!r}")
        _check_count(steps + 1, "steps")
        s = path.length * np.arange(steps + 1) / steps
        t = path.time_at(s)
        _, speed = path.timing(t)
    else:
        assert rate is not None
        if not np.isfinite(rate) or rate <= 0:
            raise InputError(f"rate must be > 0 Hz, got {rate}")
        count = int(np.ceil(path.duration * rate - 1e-9))
        _check_count(count + 1, f"{rate:g} Hz over {path.duration:.4g} s")
        t = np.append(np.arange(count) / rate, path.duration)
        s, speed = path.timing(t)
    poses, tangent, angular, seg = path.evaluate(s)
    velocity = np.concatenate([angular, tangent], axis=-1) * speed[:, None]
    return Samples(t=t, s=s, pose=poses, velocity=velocity, segment=seg)


def _check_count(count: int, what: str) -> None:
    if count > MAX_SAMPLES:
        raise InputError(
            f"{what} makes {count:,} samples, more than {MAX_SAMPLES:,}: lower the rate or the steps"
        )


def line(
    start: ArrayLike, end: ArrayLike, speed: float, accel: float | None = None, name: str = "line"
) -> Path:
    """A one-segment straight-line path between two poses (4, 4)."""
    return Path((Line(np.asarray(start), np.asarray(end)),), np.array([speed]), _accels(accel), name)


def circle(
    center: ArrayLike,
    radius: float,
    normal: ArrayLike,
    start: ArrayLike,
    speed: float,
    sweep: float = 2.0 * np.pi,
    accel: float | None = None,
    end_rotation: ArrayLike | None = None,
    name: str = "circle",
) -> Path:
    """A one-segment circular path (see `Circle`)."""
    end = None if end_rotation is None else as_array(end_rotation, (3, 3), "circle end orientation")
    arc = Circle(np.asarray(center), radius, np.asarray(normal), np.asarray(start), sweep, end)
    return Path((arc,), np.array([speed]), _accels(accel), name)


def _accels(accel: float | Sequence[float] | None) -> Array | None:
    return None if accel is None else np.atleast_1d(np.asarray(accel, dtype=np.float64))
