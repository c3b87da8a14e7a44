"""`KR5`: the KUKA KR5 Arc as a kinematic model (DH table, limits, speeds, masses) with FK and J."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim import kinematics
from kr5sim.model import check_tool_offset, read_model_facts
from kr5sim.rotations import as_array

Array = NDArray[np.float64]


def _read_only(arr: Array) -> Array:
    out = np.array(arr, dtype=np.float64)
    out.flags.writeable = False
    return out


class KR5:
    """The KR5 Arc's kinematics, built from the facts in its MJCF.

    Args:
        tool_offset: b6, the tool point's distance beyond the wrist centre along axis 6 [m].
            0 is the paper's end-effector (the wrist centre C); 0.115 is the real flange.
        model_path: robot MJCF to read; default `models/kr5_arc.xml`.

    Attributes (all read-only arrays, SI units):
        a, b, alpha: DH table columns (6,) [m, m, rad]; b[5] is `tool_offset`.
        joint_limits: (6, 2) lower and upper joint limits [rad] (the paper's Table 2).
        max_speed: (6,) KUKA data-sheet joint speeds [rad/s].
        link_masses: (6,) masses of links 1..6 [kg] (estimates; see models/README.md).
        home: (6,) the `home` keyframe [rad].
    """

    def __init__(self, tool_offset: float = 0.0, model_path: str | Path | None = None) -> None:
        facts = read_model_facts(Path(model_path) if model_path is not None else None)
        self.tool_offset = check_tool_offset(tool_offset)
        b = facts.b.copy()
        b[5] = self.tool_offset
        self.a = _read_only(facts.a)
        self.b = _read_only(b)
        self.alpha = _read_only(facts.alpha)
        self.joint_limits = _read_only(facts.joint_limits)
        self.max_speed = _read_only(facts.max_speed)
        self.link_masses = _read_only(facts.link_masses)
        self.base_mass = facts.base_mass
        self.home = _read_only(facts.home)

    def __repr__(self) -> str:
        return f"KR5(tool_offset={self.tool_offset!r})"

    def frames(self, q: ArrayLike) -> Array:
        """All DH frames 0..6 in the base frame: q (..., 6) [rad] -> (..., 7, 4, 4) [m]."""
        q = as_array(q, (6,), "joint angles q")
        return kinematics.chain_frames(q, self.a, self.b, self.alpha)

    def fk(self, q: ArrayLike) -> Array:
        """End-effector pose T = T1...T6 (paper eq. 1-4): q (..., 6) [rad] -> (..., 4, 4) [m]."""
        return self.frames(q)[..., 6, :, :]

    def wrist_center(self, q: ArrayLike) -> Array:
        """Wrist centre C, where axes 4, 5, 6 meet: q (..., 6) [rad] -> (..., 3) [m]."""
        return self.frames(q)[..., 4, :3, 3]

    def jacobian(self, q: ArrayLike) -> Array:
        """Geometric Jacobian (paper eq. 12), rows [angular; linear]: (..., 6) -> (..., 6, 6)."""
        return kinematics.jacobian_from_frames(self.frames(q))

    def manipulability(self, q: ArrayLike) -> Array:
        """Yoshikawa's measure sqrt(det(J J^T)) (paper eq. 9), computed as |det J| (J is square)."""
        measure: Array = np.abs(np.linalg.det(self.jacobian(q)))
        return measure

    def within_limits(self, q: ArrayLike) -> NDArray[np.bool_]:
        """True where every joint of q (..., 6) [rad] lies inside its range."""
        q = as_array(q, (6,), "joint angles q")
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        inside: NDArray[np.bool_] = np.all((q >= lo) & (q <= hi), axis=-1)
        return inside
