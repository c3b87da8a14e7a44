"""`CartesianPath`: segments travelled one after the other under a velocity profile (`profiles`).

A path is parameterised by the distance s its tool point travels [m]; `timing(t)` turns time into s
with the profile, `evaluate(s)` gives poses and their derivatives per metre. `retime` and `lasting`
give the same geometry at another speed. A `timed` segment (a PTP move, `kr5sim.planning.ptp`) keeps
its own time: its parameter is the time in it [s], and the profile does not apply to it. A
`Schedule` (a time-optimal re-timing, `kr5sim.planning.retiming`) replaces the profile for the whole
path with a table of s(t).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import real
from kr5sim.errors import InputError
from kr5sim.geometry import as_array, rotation_angle
from kr5sim.planning import profiles
from kr5sim.planning.segments import ON_CIRCLE_TOL, Circle, Line, Segment

Array = NDArray[np.float64]
FrozenArray = TypeVar("FrozenArray", bound=NDArray[Any])


@dataclass(frozen=True)
class Schedule:
    """A path's timing as a table: times t (m,) [s] from 0, distances s (m,) [m] from 0 to the path's
    length, path speeds sdot (m,) [m/s] >= 0, interpolated by cubic Hermite polynomials.

    Attributes:
        t: (m,) times from 0, increasing [s].
        s: (m,) distances from 0, not decreasing [m].
        sdot: (m,) path speeds, >= 0 [m/s].
    """

    t: Array
    s: Array
    sdot: Array

    def __post_init__(self) -> None:
        arrays = [np.asarray(v, dtype=np.float64) for v in (self.t, self.s, self.sdot)]
        if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1 or len(arrays[0]) < 2:
            raise InputError("a schedule needs t, s and sdot of one length >= 2", arg="schedule")
        t, s, sdot = arrays
        if not all(np.isfinite(a).all() for a in arrays) or t[0] != 0.0 or s[0] != 0.0:
            raise InputError("a schedule's t and s start at 0 and are finite", arg="schedule")
        if (np.diff(t) <= 0).any() or (np.diff(s) < 0).any() or (sdot < 0).any():
            raise InputError("a schedule's t must increase, s must not decrease, sdot >= 0", arg="schedule")
        for name, value in zip(("t", "s", "sdot"), arrays, strict=True):
            object.__setattr__(self, name, value)

    def at(self, t: Array) -> tuple[Array, Array]:
        """Distance s [m] and speed ds/dt [m/s] at times t (n,) [s] inside the table.

        Args:
            t: times (n,) [s]
        """
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        h = self.t[k + 1] - self.t[k]
        u = (t - self.t[k]) / h
        s0, s1, d0, d1 = self.s[k], self.s[k + 1], self.sdot[k] * h, self.sdot[k + 1] * h
        s = (2 * u**3 - 3 * u**2 + 1) * s0 + (u**3 - 2 * u**2 + u) * d0 + (3 * u**2 - 2 * u**3) * s1
        s = s + (u**3 - u**2) * d1
        ds = ((6 * u**2 - 6 * u) * (s0 - s1) + (3 * u**2 - 4 * u + 1) * d0 + (3 * u**2 - 2 * u) * d1) / h
        return np.clip(s, self.s[0], self.s[-1]), np.maximum(ds, 0.0)

    def time_at(self, s: Array) -> Array:
        """The time [s] the table reaches distance s (n,) [m] (Newton on the Hermite pieces).

        Args:
            s: distances (n,) [m]
        """
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        span = np.where(self.s[k + 1] > self.s[k], self.s[k + 1] - self.s[k], 1.0)
        t = self.t[k] + np.clip((s - self.s[k]) / span, 0.0, 1.0) * (self.t[k + 1] - self.t[k])
        for _ in range(8):
            value, speed = self.at(t)
            t = np.clip(t - (value - s) / np.maximum(speed, 1e-12), self.t[k], self.t[k + 1])
        return t


def _per_segment(values: ArrayLike, n: int, name: str) -> Array:
    """One number per segment (a single number is used for all)."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers, one per segment, got {values!r}") from None
    if arr.ndim > 1 or arr.size not in (1, n):
        want = "one number" if n == 1 else f"1 or {n} numbers (one per segment)"
        raise InputError(f"{name} must give {want}, got {arr.size}")
    out: Array = np.broadcast_to(arr.reshape(-1), (n,)).copy()
    return out


@dataclass(frozen=True)
class CartesianPath:
    """Segments travelled one after the other; each must start where the previous one ends.

    Attributes:
        segments: the lines and circles, in order.
        speeds: (n_segments,) Cartesian speed on each segment [m/s].
        accels: (n_segments,) acceleration limit [m/s^2] (a trapezoid per segment, from rest to
            rest), or None for the constant-speed profile.
        name: shown in reports.
        tool: the tool a task file names for it (a library name or a TOML file; `kr5sim.run` and the
            command line use it unless told another), or None.
        payload: the load a task file puts on the flange, {"mass_kg", "com_mm", "inertia_kg_m2"}
            (`kr5sim.run` simulates it unless given another), or None.
        schedule: a table of s(t) that replaces the profile (`kr5sim.planning.retiming.feasible`),
            or None.
        obstacles: the task's obstacles, each {"name", "shape" (box, cylinder, sphere), "size" [m],
            "pose" (4 x 4 in the base frame, as lists)}: checked by `kr5sim.sim.CollisionChecker`,
            compiled into the simulated scene and drawn in videos.
        q_start: (6,) the configuration [rad] the path starts in where the task says so (its start
            pose's KUKA status and turn), or None: the planner then starts from the run's q_start.
    """

    segments: tuple[Segment, ...]
    speeds: Array
    accels: Array | None = None
    name: str = "path"
    tool: str | None = None
    payload: dict[str, Any] | None = None
    schedule: Schedule | None = None
    obstacles: tuple[dict[str, Any], ...] = ()
    q_start: Array | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.segments, tuple | list) or not self.segments:
            raise InputError("a path needs a tuple of at least one line or circle", arg="segments")
        if not all(isinstance(seg, Line | Circle) or getattr(seg, "timed", False) for seg in self.segments):
            raise InputError("a path's segments must be Line, Circle or PTP objects", arg="segments")
        object.__setattr__(self, "segments", tuple(self.segments))
        if not isinstance(self.name, str):
            raise InputError(f"must be text, got {self.name!r}", arg="name")
        n = len(self.segments)
        speeds = _per_segment(self.speeds, n, "speeds")
        if not (np.isfinite(speeds).all() and (speeds > 0).all()):
            raise InputError(f"the Cartesian speed must be > 0 m/s, got {speeds.tolist()}", arg="speed")
        object.__setattr__(self, "speeds", speeds)
        if self.accels is not None:
            accels = _per_segment(self.accels, n, "accels")
            if not (np.isfinite(accels).all() and (accels > 0).all()):
                raise InputError(
                    f"the Cartesian acceleration must be > 0 m/s^2, got {accels.tolist()}", arg="accel"
                )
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

    # The per-segment tables are computed once per path (a path is immutable): the simulation asks for
    # poses every chunk, and recomputing them there made a run quadratic in its number of moves.
    @cached_property
    def lengths(self) -> Array:
        """(n_segments,) segment lengths [m] (read-only)."""
        return _frozen(np.array([seg.length for seg in self.segments]))

    @property
    def length(self) -> float:
        """Total distance travelled [m] (a timed segment, a PTP move, counts its duration [s])."""
        return float(self.lengths.sum())

    @cached_property
    def timed(self) -> NDArray[np.bool_]:
        """(n_segments,) which segments keep their own time (PTP moves) (read-only)."""
        out: NDArray[np.bool_] = _frozen(
            np.array([bool(getattr(seg, "timed", False)) for seg in self.segments])
        )
        return out

    @cached_property
    def durations(self) -> Array:
        """(n_segments,) time to travel each segment under the profile (or the schedule) [s] (read-only)."""
        if self.schedule is not None:
            return _frozen(np.diff(self.schedule.time_at(self._ends)))
        out = profiles.durations(self.lengths, self.speeds, self.accels)
        return _frozen(np.where(self.timed, self.lengths, out))

    @cached_property
    def _ends(self) -> Array:
        """(n_segments + 1,) the distance [m] at each segment's start, then the path's length."""
        return _frozen(np.concatenate([[0.0], np.cumsum(self.lengths)]))

    @cached_property
    def _starts(self) -> Array:
        """(n_segments,) the time [s] each segment starts under the profile."""
        return _frozen(np.concatenate([[0.0], np.cumsum(self.durations)[:-1]]))

    @property
    def peak_speed(self) -> float | None:
        """The fastest the TCP moves along the path's lines and circles [m/s] (a profile's ramps may
        keep a short segment below its speed; the schedule's table if re-timed); None if it has
        none (PTP moves only, timed by their axes)."""
        moving = ~self.timed
        if not moving.any():
            return None
        if self.schedule is not None:
            seg = self._segment_of(self.schedule.s)
            return float(self.schedule.sdot[moving[seg]].max())
        if self.accels is None:
            return float(self.speeds[moving].max())
        return float(profiles.peak_speed(self.lengths, self.speeds, self.accels)[moving].max())

    @property
    def duration(self) -> float:
        """Total travel time [s]."""
        if self.schedule is not None:
            return float(self.schedule.t[-1])
        return float(self.durations.sum())

    def timing(self, t: Array) -> tuple[Array, Array]:
        """Distance s [m] and speed ds/dt [m/s] at times t (n,) [s]; before 0 and after the end the
        path is at rest at its start and end.

        Args:
            t: times (n,) [s]
        """
        t = np.asarray(t, dtype=np.float64)
        moving = (t >= 0.0) & (t <= self.duration)
        clipped = np.clip(t, 0.0, self.duration)
        if self.schedule is not None:
            s, speed = self.schedule.at(clipped)
            return s, np.where(moving, speed, 0.0)
        starts = self._starts
        seg = np.clip(np.searchsorted(starts, clipped, side="right") - 1, 0, len(self.segments) - 1)
        offset = self._ends[seg]
        tau = clipped - starts[seg]
        s, speed = profiles.distance_at(tau, *self._per_sample(seg))
        own = self.timed[seg]  # a PTP move: its parameter is its time
        s, speed = np.where(own, tau, s), np.where(own, 1.0, speed)
        return offset + s, np.where(moving, speed, 0.0)

    def time_at(self, s: Array) -> Array:
        """Inverse of `timing`: the time [s] the profile reaches distance s (n,) [m].

        Args:
            s: distances along the path (n,) [m]
        """
        s = np.clip(s, 0.0, self.length)
        if self.schedule is not None:
            return self.schedule.time_at(s)
        offsets, seg = self._ends, self._segment_of(s)
        start = self._starts[seg]
        sigma = s - offsets[seg]
        inside = np.where(self.timed[seg], sigma, profiles.time_at(sigma, *self._per_sample(seg)))
        out: Array = start + inside
        return out

    def _segment_of(self, s: Array) -> NDArray[np.int_]:
        """The segment index of each distance s (n,) [m] along the path."""
        seg: NDArray[np.int_] = np.clip(
            np.searchsorted(self._ends, s, side="right") - 1, 0, len(self.segments) - 1
        )
        return seg

    def _per_sample(self, seg: NDArray[np.int_]) -> tuple[Array, Array, Array | None]:
        """Length, speed and acceleration of each sample's segment."""
        accel = None if self.accels is None else self.accels[seg]
        return self.lengths[seg], self.speeds[seg], accel

    def evaluate(self, s: Array) -> tuple[Array, Array, Array, NDArray[np.int_]]:
        """Poses, tangents, angular rates per metre and segment index at distances s (n,) [m].

        Args:
            s: distances along the path (n,) [m], clipped to [0, length]

        Returns:
            Poses (n, 4, 4) [m], tangents dp/ds (n, 3) [-], angular rates dw/ds (n, 3) [rad/m] and
            segment indices (n,).
        """
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        offsets, seg = self._ends, self._segment_of(s)
        poses, tangent, rate = np.empty((len(s), 4, 4)), np.empty((len(s), 3)), np.empty((len(s), 3))
        order = np.argsort(seg, kind="stable")  # the samples of each segment together: one call each
        for idx in np.split(order, np.flatnonzero(np.diff(seg[order])) + 1) if len(s) else ():
            k = int(seg[idx[0]])
            poses[idx], tangent[idx], rate[idx] = self.segments[k].evaluate(s[idx] - offsets[k])
        return poses, tangent, rate, seg

    def poses_at(self, t: Array) -> Array:
        """The desired poses (n, 4, 4) at times t (n,) [s].

        Args:
            t: times (n,) [s]
        """
        s, _ = self.timing(t)
        poses, _, _, _ = self.evaluate(s)
        return poses

    def twists_at(self, t: Array) -> Array:
        """The desired twists (n, 6) at times t (n,) [s]: [angular rad/s; linear m/s], base frame.

        Args:
            t: times (n,) [s]
        """
        s, speed = self.timing(t)
        _, tangent, rate, _ = self.evaluate(s)
        out: Array = np.concatenate([rate, tangent], axis=1) * speed[:, None]
        return out


def _frozen(values: FrozenArray) -> FrozenArray:
    """`values`, made read-only (a path's cached tables are shared by every caller)."""
    values.flags.writeable = False
    return values


def retime(path: CartesianPath, speed: float | None = None, accel: float | None = None) -> CartesianPath:
    """The same path with every segment's speed [m/s] and/or acceleration [m/s^2] replaced
    (None keeps it; accel 0 means the constant-speed profile).

    Args:
        path: the path
        speed: the Cartesian speed of every segment [m/s]; None keeps the path's
        accel: the acceleration limit of every segment [m/s^2]; 0: constant speed; None keeps the path's
    """
    n = len(path.segments)
    speeds = path.speeds if speed is None else np.full(n, real(speed, "speed"))
    accel = None if accel is None else real(accel, "accel")
    accels = path.accels if accel is None else (None if accel == 0 else np.full(n, accel))
    return dataclasses.replace(path, speeds=speeds, accels=accels, schedule=None)


def lasting(path: CartesianPath, duration: float) -> CartesianPath:
    """`path` at the one speed that makes it take `duration` [s] under its profile (see
    `profiles.speed_for_duration`).

    Args:
        path: a path of lines and circles
        duration: the travel time wanted [s]

    Raises:
        InputError: the path has PTP moves, or its ramps cannot meet `duration`.
    """
    if path.timed.any():
        raise InputError(
            "a duration applies to paths of lines and circles only: this one has PTP moves", arg="duration"
        )
    fitted = retime(path, profiles.speed_for_duration(path.length, path.accels, duration))
    if abs(fitted.duration - duration) > 1e-6:  # a segment too short to reach that speed
        raise InputError(
            f"duration {duration:g} s cannot be met with trapezoids on every segment (the shortest "
            f"segments never reach the speed); it would take {fitted.duration:.3f} s",
            arg="duration",
        )
    return fitted


def line(
    start: ArrayLike, end: ArrayLike, speed: float, accel: float | None = None, name: str = "line"
) -> CartesianPath:
    """A one-segment straight-line path between two poses (4, 4).

    Args:
        start: start pose (4, 4) [m]
        end: end pose (4, 4) [m]; the orientation is slerped from start to end
        speed: Cartesian speed [m/s]
        accel: acceleration limit of the trapezoidal profile [m/s^2]; None: constant speed
        name: shown in reports
    """
    return CartesianPath((Line(np.asarray(start), np.asarray(end)),), np.array([speed]), _accels(accel), name)


def circle(  # noqa: PLR0913  (a circle's geometry and timing: each a documented keyword)
    center: ArrayLike,
    radius: float,
    normal: ArrayLike,
    start: ArrayLike,
    speed: float,
    sweep: float = 2.0 * np.pi,
    accel: float | None = None,
    end_rotation: ArrayLike | None = None,
    name: str = "circle",
) -> CartesianPath:
    """A one-segment circular path (see `Circle`).

    Args:
        center: centre (3,) [m]
        radius: radius [m], > 0
        normal: axis (3,) (any length > 0); the arc runs counter-clockwise seen from its tip
        start: start pose (4, 4) [m], its position on the circle
        speed: Cartesian speed [m/s]
        sweep: arc angle [rad]; negative runs clockwise
        accel: acceleration limit of the trapezoidal profile [m/s^2]; None: constant speed
        end_rotation: orientation at the end (3, 3), reached by slerp; None keeps the start's
        name: shown in reports
    """
    end = None if end_rotation is None else as_array(end_rotation, (3, 3), "circle end orientation")
    arc = Circle(np.asarray(center), radius, np.asarray(normal), np.asarray(start), sweep, end)
    return CartesianPath((arc,), np.array([speed]), _accels(accel), name)


def _accels(accel: float | Sequence[float] | None) -> Array | None:
    if accel is None:
        return None
    values = [accel] if isinstance(accel, int | float) else list(accel)
    return np.array([real(a, "accel") for a in values])
