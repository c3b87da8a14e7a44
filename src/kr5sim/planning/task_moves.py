"""The moves of a task file: its poses in the file's units, convention and base frame (`Poses`), and
the segment each [[moves]] table describes: a line, a circle or a PTP move (`ptp_move`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kr5sim.errors import InputError, UnreachableError
from kr5sim.geometry import abc_to_matrix, kuka_axes_to_theta, make_pose, zyz_to_matrix
from kr5sim.planning.moves import Chain
from kr5sim.planning.segments import Circle, Line, Segment
from kr5sim.planning.toml_reader import Reader, numbers, short

EULER = {"zyz": "ZYZ phi, theta, psi: R = Rz Ry Rz", "abc": "KUKA's A, B, C [deg]: R = Rz(A) Ry(B) Rx(C)"}
_MOVE_KEYS = {
    "line": {"type", "to", "speed", "accel"},
    "circle": {"type", "center", "radius", "normal", "sweep", "orientation", "speed", "accel"},
    "ptp": {"type", "to", "joints", "axes", "branch", "override"},
}


class Poses:
    """A task's named poses, its angle unit and its Euler convention (ZYZ or KUKA's ABC): `of` turns a
    name or six numbers into a pose, `rotation` three angles into a rotation matrix."""

    def __init__(self, data: dict[str, Any], where: str) -> None:
        angles = data.get("angles", "deg")
        if angles not in ("deg", "rad"):
            raise InputError(f"{where}.angles: must be 'deg' or 'rad', got {angles!r}")
        self.degrees = angles == "deg"
        self.to_rad = np.pi / 180.0 if self.degrees else 1.0
        euler = data.get("euler", "zyz")
        if not isinstance(euler, str) or euler not in EULER:
            known = "; ".join(f"{k!r} ({v})" for k, v in EULER.items())
            raise InputError(f"{where}.euler: must be one of {known} for the whole file, got {short(euler)}")
        if euler == "abc" and not self.degrees:
            raise InputError(
                f"{where}.angles: KUKA's A, B, C are degrees: drop angles = 'rad' with euler = 'abc'"
            )
        self.abc = euler == "abc"
        self.base = np.eye(4)  # the frame the file's poses are given in (KUKA BASE_DATA)
        if "base" in data:
            self.base = self._vector(data["base"], f"{where}.base")
        names = data.get("poses", {})
        if not isinstance(names, dict):
            raise InputError(f"{where}.poses: must be a table of name = [x, y, z, phi, theta, psi]")
        self.named = {name: self._vector(value, f"{where}.poses.{name}") for name, value in names.items()}

    def rotation(self, angles: np.ndarray) -> np.ndarray:
        """(3, 3) in the robot's base frame of three angles in the file's unit, convention and base."""
        out: np.ndarray = self.base[:3, :3] @ self._local(angles)
        return out

    def point(self, xyz: np.ndarray) -> np.ndarray:
        """A position given in the file's base frame, in the robot's [m]."""
        out: np.ndarray = self.base[:3, :3] @ xyz + self.base[:3, 3]
        return out

    def direction(self, v: np.ndarray) -> np.ndarray:
        """A direction given in the file's base frame, in the robot's."""
        out: np.ndarray = self.base[:3, :3] @ v
        return out

    def _local(self, angles: np.ndarray) -> np.ndarray:
        return abc_to_matrix(angles) if self.abc else zyz_to_matrix(angles * self.to_rad)

    def _vector(self, value: Any, key: str) -> np.ndarray:
        vec = numbers(value, 6, key)
        out: np.ndarray = self.base @ make_pose(vec[:3], self._local(vec[3:]))
        return out

    def of(self, value: Any, key: str) -> np.ndarray:
        if isinstance(value, str):
            if value not in self.named:
                known = ", ".join(self.named) or "none defined"
                raise InputError(f"{key}: no pose named {value!r} in [poses] ({known})")
            return self.named[value]
        return self._vector(value, key)


def segment_of(move: dict[str, Any], key: str, current: np.ndarray, poses: Poses) -> tuple[Segment, Reader]:
    """The line or circle a [[moves]] table describes, starting at the pose `current`."""
    kind = move.get("type")
    if not isinstance(kind, str) or kind not in _MOVE_KEYS:
        Reader(move, key, set().union(*_MOVE_KEYS.values()))  # a misspelt key first ('tpye')
        raise InputError(f"{key}.type: must be 'line', 'circle' or 'ptp', got {kind!r}")
    m = Reader(move, key, _MOVE_KEYS[kind])
    try:
        if kind == "line":
            if not m.has("to"):
                raise InputError(f"{key}: missing key 'to' (a pose name or six numbers)")
            return Line(current, poses.of(move["to"], f"{key}.to")), m
        end_rot = None
        if m.has("orientation"):
            end_rot = poses.rotation(m.vector("orientation", 3))
        full_turn = 360.0 if poses.degrees else 2 * np.pi
        arc = Circle(
            poses.point(m.vector("center", 3)),
            m.number("radius", positive=True),
            poses.direction(m.vector("normal", 3)),
            current,
            m.number("sweep", full_turn) * poses.to_rad,
            end_rot,
        )
        return arc, m
    except InputError as exc:
        message = str(exc)
        raise InputError(message if message.startswith(key) else f"{key}: {message}") from None


def ptp_move(chain: Chain, move: dict[str, Any], key: str, poses: Poses, top: Reader) -> Segment:
    """The PTP move a [[moves]] table describes: `to` a pose (with `branch`), `joints` (the DH angles
    theta1..6 in the file's unit) or `axes` (KUKA's A1..A6 [deg]), at `override` [%] (the move's, else
    the task's)."""
    m = Reader(move, key, _MOVE_KEYS["ptp"])
    if [m.has("to"), m.has("joints"), m.has("axes")].count(True) != 1:
        raise InputError(
            f"{key}: give one of `to` (a pose name or six numbers), `joints` (theta1..6) or `axes`"
            " (A1..A6 deg)"
        )
    percent = m.number("override", positive=True) if m.has("override") else None
    if percent is None and top.has("override"):
        percent = top.number("override", positive=True)
    branch = move.get("branch", "nearest")
    try:
        if m.has("joints"):
            return chain.ptp(m.vector("joints", 6) * poses.to_rad, None, branch, percent)  # type: ignore[no-any-return]
        if m.has("axes"):
            return chain.ptp(kuka_axes_to_theta(m.vector("axes", 6)), None, branch, percent)  # type: ignore[no-any-return]
        return chain.ptp(None, poses.of(move["to"], f"{key}.to"), branch, percent)  # type: ignore[no-any-return]
    except UnreachableError as exc:
        raise UnreachableError(f"{key}: {exc.reason}", None, exc.pose, exc.pose_text) from None
    except InputError as exc:
        message = str(exc)
        raise InputError(message if message.startswith(key) else f"{key}: {message}") from None
