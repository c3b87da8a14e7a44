"""`KR5`: the KUKA KR5 Arc as a kinematic model (DH table, limits, speeds, masses) with FK and J."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError, UnreachableError
from kr5sim.geometry.angles import wrap_angle
from kr5sim.geometry.arrays import as_array, check_rotation
from kr5sim.geometry.rotations import describe_pose
from kr5sim.kinematics import chain, ik_batch, ik_one, status
from kr5sim.kinematics.ik import BRANCH_LABELS, IKResult, check_kr5_structure
from kr5sim.kinematics.model import read_model_facts
from kr5sim.kinematics.selection import (
    BranchPath,
    check_criterion,
    follow_branches,
    mass_weights,
)
from kr5sim.kinematics.tool import get_tool

Array = NDArray[np.float64]


def _read_only(arr: Array) -> Array:
    out = np.array(arr, dtype=np.float64)
    out.flags.writeable = False
    return out


def _last_row_defect(t: Array) -> float:
    """Largest deviation of the poses' (..., 4, 4) last rows from [0, 0, 0, 1]."""
    if t.ndim == 2:
        x0, x1, x2, x3 = t[3].tolist()
        return float(max(abs(x0), abs(x1), abs(x2), abs(x3 - 1.0)))
    return float(np.abs(t[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max()) if t.size else 0.0


class KR5:
    """The KR5 Arc's kinematics, built from the facts in its MJCF.

    Args:
        tool_offset: b6, the tool point's distance beyond the wrist centre along axis 6 [m], with
            frame 6's axes: the paper's shorthand. 0 is its end-effector (the wrist centre C).
        model_path: robot MJCF to read; default `models/kr5_arc.xml`.
        tool: the tool instead (`get_tool`): a `Tool`, b6 [m], a library name (models/tools.toml:
            "point-c", "flange", "torch"), a TOML file, or a (4, 4) flange-to-TCP transform [m] in
            KUKA's flange frame. FK, the Jacobian, IK and everything built on them are of its TCP.

    Attributes:
        tool: the `Tool`.
        tool_offset: its TCP's distance along axis 6 from C [m] (b6).
        a: DH link lengths (6,) [m] (read-only, as all arrays here).
        b: DH offsets (6,) [m]; b[5] is `tool_offset`: DH frame 6 is then the TCP for the b6
            shorthand; a tool off axis 6 or turned is the transform beyond it.
        alpha: DH twists (6,) [rad].
        joint_limits: (6, 2) lower and upper joint limits [rad] (the paper's Table 2).
        max_speed: (6,) KUKA data-sheet joint speeds [rad/s].
        link_masses: (6,) masses of links 1..6 [kg] (estimates; see models/README.md).
        base_mass: the base's mass [kg].
        home: (6,) the `home` keyframe [rad].
        weights: (3,) the eq. 8 link-mass weights of joints 1-3 [-].
        dh_floats: the DH table (a, b, cos alpha, sin alpha) as plain floats, for the one-configuration
            kinematics.
    """

    def __init__(
        self, tool_offset: float = 0.0, model_path: str | Path | None = None, tool: object = None
    ) -> None:
        facts = read_model_facts(Path(model_path) if model_path is not None else None)
        self.tool = get_tool(tool, tool_offset)  # type: ignore[arg-type]
        self.tool_offset = float(self.tool.frame6[2, 3])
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
        self.weights = _read_only(mass_weights(facts.link_masses))  # eq. 8, joints 1-3
        check_kr5_structure(self.a, self.b, self.alpha)
        frame6 = self._tool_frame6 = None if self.tool.axial else self.tool.frame6  # None: the b6 shorthand
        self._geometry = ik_one.geometry(
            self.a.tolist(),
            self.b.tolist(),
            self.joint_limits.tolist(),
            None if frame6 is None else frame6.tolist(),
        )
        # the tool beyond DH frame 6 (at b6): None for the b6 shorthand
        self._beyond: Array | None = None
        self._rest: chain.Rest | None = None
        if frame6 is not None:
            beyond = frame6.copy()
            beyond[2, 3] = 0.0
            self._beyond = _read_only(beyond)
            rows = beyond[:3, :3].tolist()
            self._rest = (tuple(tuple(r) for r in rows), (float(beyond[0, 3]), float(beyond[1, 3])))
        # the DH table as plain floats, for the one-configuration kinematics of the step planners
        self.dh_floats: chain.DH = (
            self.a.tolist(),
            self.b.tolist(),
            np.cos(self.alpha).tolist(),
            np.sin(self.alpha).tolist(),
        )

    def pose_and_jacobian_one(self, q: Sequence[float]) -> tuple[Array, Array]:
        """End pose (4, 4) and Jacobian (6, 6), rows [angular; linear], of ONE configuration q (6,)
        [rad], in plain floats: for step-by-step planners, where numpy's per-call overhead dominates.

        Args:
            q: one configuration (6,) [rad]
        """
        return chain.pose_and_jacobian_one(q, self.dh_floats, self._rest)

    def solve_jacobian_one(self, q: Sequence[float], dx: Sequence[float]) -> list[float] | None:
        """dq = J(q)^-1 dx [rad] for ONE configuration q (6,) [rad] and twist or increment dx (6,)
        [angular; linear]: two 3x3 solves on the wrist partition, the same dq as the 6x6 solve. None
        where J is singular.

        Args:
            q: one configuration (6,) [rad]
            dx: twist or pose increment (6,) [rad, m] ([angular; linear])
        """
        return chain.solve_jacobian_one(q, dx, self.dh_floats, self._rest)

    def wrist_fk_one(self, q: Sequence[float]) -> chain.WristFK:
        """End frame (x, y, z, p) [m] of ONE configuration q (6,) [rad] in closed form, in plain floats,
        with the terms `wrist_solve_one` reuses: for the closed-loop planner.

        Args:
            q: one configuration (6,) [rad]
        """
        return chain.wrist_fk_one(q, self.dh_floats, self._rest)

    def wrist_solve_one(self, fk: chain.WristFK, dx: Sequence[float], sigma: float) -> list[float] | None:
        """dq = J^-1 dx [rad] at `wrist_fk_one`'s configuration, for dx (6,) [angular; linear], where a
        cheap bound proves that J's smallest singular value is >= sigma; None where it may be smaller.

        Args:
            fk: `wrist_fk_one`'s result for the configuration
            dx: twist or pose increment (6,) [rad, m] ([angular; linear])
            sigma: the smallest singular value of J accepted [-]
        """
        return chain.wrist_solve_one(fk, dx, sigma)

    def __repr__(self) -> str:
        if self.tool.axial:
            return f"KR5(tool_offset={self.tool_offset!r})"
        return f"KR5(tool={self.tool.name!r})"

    def frames(self, q: ArrayLike) -> Array:
        """All DH frames 0..6 in the base frame (frame 6 at b6; `fk` is the TCP): q (..., 6) [rad] ->
        (..., 7, 4, 4) [m].

        Args:
            q: joint angles (..., 6) [rad]
        """
        q = as_array(q, (6,), "joint angles q")
        return chain.all_frames(q, self.a, self.b, self.alpha)

    def fk(self, q: ArrayLike) -> Array:
        """The TCP's pose T = T1...T6 (paper eq. 1-4), then the tool beyond frame 6: q (..., 6) [rad]
        -> (..., 4, 4) [m].

        Args:
            q: joint angles (..., 6) [rad]
        """
        q = as_array(q, (6,), "joint angles q")
        end = chain.end_frame(q, self.a, self.b, self.alpha)
        return end if self._beyond is None else end @ self._beyond

    def wrist_center(self, q: ArrayLike) -> Array:
        """Wrist centre C, where axes 4, 5, 6 meet: q (..., 6) [rad] -> (..., 3) [m].

        Args:
            q: joint angles (..., 6) [rad]
        """
        return self.frames(q)[..., 4, :3, 3]

    def jacobian(self, q: ArrayLike) -> Array:
        """Geometric Jacobian (paper eq. 12), rows [angular; linear]: (..., 6) -> (..., 6, 6).

        Args:
            q: joint angles (..., 6) [rad]

        Returns:
            J (..., 6, 6): angular rows [rad/rad], linear rows [m/rad].
        """
        q = as_array(q, (6,), "joint angles q")
        if self._beyond is None:
            return chain.jacobian(q, self.a, self.b, self.alpha)
        return self.fk_and_jacobian(q)[1]

    def fk_and_jacobian(self, q: ArrayLike) -> tuple[Array, Array]:
        """`fk` (..., 4, 4) [m] and `jacobian` (..., 6, 6) of q (..., 6) [rad] from one walk of the DH
        chain: the same values as the two calls, for a plan's diagnostics.

        Args:
            q: joint angles (..., 6) [rad]
        """
        q = as_array(q, (6,), "joint angles q")
        end, jac = chain.end_and_jacobian(q, self.a, self.b, self.alpha)
        if self._beyond is not None:  # the TCP off axis 6: v_tcp = v_6 + w x d, d = R6 (x, y, 0)
            d = end[..., :3, :3] @ self._beyond[:3, 3]
            jac[..., 3:, :] += np.cross(jac[..., :3, :], d[..., :, None], axis=-2)
            end = end @ self._beyond
        return end, jac

    def manipulability(self, q: ArrayLike) -> Array:
        """Yoshikawa's measure sqrt(det(J J^T)) (paper eq. 9), computed as |det J| (J is square).

        Args:
            q: joint angles (..., 6) [rad]

        Returns:
            The measure (...,) [m^3].
        """
        measure: Array = np.abs(np.linalg.det(self.jacobian(q)))
        return measure

    def within_limits(self, q: ArrayLike) -> NDArray[np.bool_]:
        """True where every joint of q (..., 6) [rad] lies inside its range.

        Args:
            q: joint angles (..., 6) [rad]
        """
        q = as_array(q, (6,), "joint angles q")
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        inside: NDArray[np.bool_] = np.all((q >= lo) & (q <= hi), axis=-1)
        return inside

    def ik(self, pose: ArrayLike, q_ref: ArrayLike | None = None, check: bool = True) -> IKResult:
        """All eight closed-form IK branches (paper section 2.1) for poses (..., 4, 4) [m].

        Args:
            pose: end-effector poses; build them with `make_pose` or `vector_to_pose`.
            q_ref: previous joint angles (..., 6) [rad]: each joint is returned as its equivalent
                nearest them, and angles undefined at an exact singularity keep their value.
            check: compute each branch's FK residual.

        Returns:
            `IKResult` with branches in the fixed slots of `kr5sim.kinematics.ik.BRANCH_LABELS`.
        """
        t = as_array(pose, (4, 4), "pose")
        check_rotation(t[..., :3, :3], "the pose's rotation part")
        if _last_row_defect(t) > 1e-9:
            raise InputError("the pose's last row must be [0, 0, 0, 1]: give a homogeneous transform")
        ref = None if q_ref is None else as_array(q_ref, (6,), "reference joint angles q_ref")
        if ref is not None and ref.ndim > 1:
            try:
                shape = np.broadcast_shapes(t.shape[:-2], ref.shape[:-1])
            except ValueError:
                raise InputError(f"q_ref {ref.shape} does not broadcast with the poses {t.shape}") from None
            t = np.broadcast_to(t, (*shape, 4, 4))
        return self._solve(t, ref, check)

    def _solve(self, t: Array, ref: Array | None, check: bool) -> IKResult:
        """`ik` of poses already checked (or made by FK): the closed form, without the input checks.
        One pose (4, 4) with at most one reference (6,) goes through plain floats (`ik_one`)."""
        if t.ndim == 2 and (ref is None or ref.ndim == 1):
            return ik_one.solve_one(t.tolist(), self._geometry, None if ref is None else ref.tolist(), check)
        if t.shape[:-2] == (1,) and (ref is None or ref.shape in ((6,), (1, 6))):  # a batch of one
            one = ik_one.solve_one(
                t[0].tolist(), self._geometry, None if ref is None else ref.ravel().tolist(), check
            )
            return IKResult(**{f.name: getattr(one, f.name)[None] for f in dataclasses.fields(one)})
        return ik_batch.solve(t, self.a, self.b, self.alpha, self.joint_limits, ref, check, self._tool_frame6)

    def check_configuration(self, q: ArrayLike, name: str = "q") -> Array:
        """One configuration q (6,) [rad] inside the joint limits, else InputError naming the joint.

        Args:
            q: one configuration (6,) [rad]
            name: the argument's name, for the error message

        Raises:
            InputError: not 6 finite angles, or a joint outside its range.
        """
        arr = as_array(q, (6,), name)
        if arr.shape != (6,):
            raise InputError(f"must be one configuration of 6 joint angles, got shape {arr.shape}", arg=name)
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        outside = np.flatnonzero((arr < lo) | (arr > hi))
        if outside.size:
            j = int(outside[0])
            raise InputError(
                f"theta{j + 1} (DH) is at {np.degrees(arr[j]):.2f} deg, outside its range"
                f" {np.degrees(lo[j]):.0f} .. {np.degrees(hi[j]):.0f} deg",
                arg=name,
            )
        return arr

    def classify(self, q: ArrayLike) -> tuple[NDArray[np.int_], NDArray[np.bool_]]:
        """Which IK branch each configuration q (N, 6) [rad] is on: slots (N,) (-1 if none matches to
        1e-6 rad) and that branch's singularity flag (N,).

        Args:
            q: configurations (N, 6) [rad]
        """
        qn = as_array(q, (6,), "joint angles q").reshape(-1, 6)
        return self.classify_fk(qn, self.fk(qn))

    def classify_fk(self, q: ArrayLike, poses: Array) -> tuple[NDArray[np.int_], NDArray[np.bool_]]:
        """`classify` of q (N, 6) [rad] whose FK poses (N, 4, 4) [m] are given: `fk(q)` as it returns
        them (or `fk_and_jacobian`), not computed again. Other poses give meaningless slots.

        Args:
            q: configurations (N, 6) [rad]
            poses: their FK poses (N, 4, 4) [m]
        """
        qn = as_array(q, (6,), "joint angles q").reshape(-1, 6)
        res = self._solve(np.reshape(poses, (-1, 4, 4)), qn, check=False)  # FK's poses need no checking
        gap = np.abs(wrap_angle(res.q - qn[:, None, :])).max(axis=-1)
        match = res.exists & (gap < 1e-6)
        slot = np.where(match.any(axis=-1), np.argmax(match, axis=-1), -1)
        singular = res.singular[np.arange(len(qn)), np.maximum(slot, 0)] & (slot >= 0)
        return slot, singular

    def status_turn(self, q: ArrayLike) -> tuple[NDArray[np.int_], NDArray[np.int_]]:
        """KUKA's status S and turn T of configurations q (..., 6) [rad]: two int arrays (...)
        (`kr5sim.kinematics.status`).

        Args:
            q: configurations (..., 6) [rad]
        """
        return status.status_turn(self, q)

    def ik_status(
        self, pose: ArrayLike, s: int, t: int | None = None, q_ref: ArrayLike | None = None
    ) -> Array:
        """The configuration (6,) [rad] a KRC takes for a pose (4, 4) [m] with status S and turn T
        (T None: the turn nearest `q_ref`, default `home`); UnreachableError naming why if none fits
        (`kr5sim.kinematics.status.ik_status`).

        Args:
            pose: one pose (4, 4) [m]
            s: KUKA's status S (0..255; bits 0..2 count)
            t: KUKA's turn T (0..63), or None
            q_ref: the configuration to stay nearest (6,) [rad]; None: `home`
        """
        return status.ik_status(self, pose, s, t, q_ref)

    def solutions(self, pose: ArrayLike, q_ref: ArrayLike | None = None) -> dict[str, Array]:
        """The usable IK branches of one pose (4, 4): {label: q (6,) [rad]}, in slot order.

        Args:
            pose: one pose (4, 4) [m]
            q_ref: the configuration (6,) [rad] whose nearest equivalents are returned; None: 0

        Raises:
            UnreachableError: no branch exists inside the joint limits; the message says why.
        """
        t = as_array(pose, (4, 4), "pose")
        if t.ndim != 2:
            raise InputError(f"solutions() takes one (4, 4) pose, got shape {t.shape}; use ik() for batches")
        if q_ref is not None and np.shape(q_ref) != (6,):
            raise InputError(f"must be one configuration (6,), got shape {np.shape(q_ref)}", arg="q_ref")
        res = self.ik(t, q_ref)
        if not res.within_limits.any():
            raise UnreachableError(str(res.reason.item()), pose=t, pose_text=describe_pose(t))
        return {BRANCH_LABELS[k]: res.q[k] for k in np.flatnonzero(res.within_limits)}

    def follow(
        self, poses: ArrayLike, q_start: ArrayLike | None = None, criterion: str = "all"
    ) -> BranchPath:
        """Solve a path pose by pose, choosing one branch per sample with a selection criterion.

        Args:
            poses: (N, 4, 4) path samples [m].
            q_start: the configuration the arm starts from [rad]; the first sample's branch is the
                one nearest it by the criterion. Default: `home`, except that `manipulability` then
                picks the first branch by eq. 9. Later samples use the criterion against the previous
                sample (`manipulability` uses `all` there).
            criterion: one of `kr5sim.kinematics.selection.CRITERIA`.

        Raises:
            UnreachableError: naming the first sample with no usable branch, its pose and the reason.
        """
        check_criterion(criterion)
        t = as_array(poses, (4, 4), "poses")
        if t.ndim != 3 or len(t) == 0:
            raise InputError(f"poses must have shape (N, 4, 4) with N >= 1, got {t.shape}")
        res = self.ik(t, check=False)
        if criterion == "manipulability" and q_start is None:
            start = None
        else:
            start = np.asarray(self.home if q_start is None else self.check_configuration(q_start, "q_start"))
        q_out, slots = follow_branches(
            res,
            t,
            start,
            criterion,
            self.weights,
            self.joint_limits,
            resolve=lambda k, prev: self._solve(t[k], prev, check=False),  # t was checked above
            manipulability=self.manipulability,
        )
        n = len(t)
        change = np.zeros(n, dtype=bool)
        change[1:] = slots[1:] != slots[:-1]
        singular: NDArray[np.bool_] = np.take_along_axis(res.singular, slots[:, None], axis=1)[:, 0]
        return BranchPath(q=q_out, slot=slots, branch_change=change, singular=singular)
