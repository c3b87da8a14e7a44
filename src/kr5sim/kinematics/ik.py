"""Closed-form inverse kinematics of the KR5 Arc: all eight branches (paper section 2.1).

This module holds the result type, the tolerances and the reasons a pose is unreachable; the
closed form itself is in `ik_batch` (any number of poses, batch-last numpy) and `ik_one` (one pose in
plain floats), which tests/test_ik_fast.py holds equal. `KR5.ik` picks between them.

The wrist centre C = p - b6 z_e depends on theta1..3 only (paper Fig. 2). With the DH table of
models/kr5_arc.xml, C in the base frame is

    C = (cos th1 (a1 + X), sin th1 (a1 + X), b1 + Y),   [X, Y] = Rz(th2) [u, v],
    u = a2 + a3 cos th3 + b4 sin th3,  v = a3 sin th3 - b4 cos th3,

so th1 = atan2(Cy, Cx) (shoulder front) or that + pi (back); X^2 + Y^2 fixes th3 through
a3 cos th3 + b4 sin th3 = L cos(th3 - phi3) with L = hypot(a3, b4), phi3 = atan2(b4, a3) (elbow up
or down); th2 = atan2(Y, X) - atan2(v, u), where with k = cos(th3 - phi3) u = a2 + L k and
v = +-L sqrt(1 - k^2). Because alpha4 = -pi/2 and alpha5 = +pi/2 the wrist
rotation R36 = R03^T R is Rz(th4) Ry(th5) Rz(th6): ZYZ angles, with th5 >= 0 (no flip) or <= 0 (flip).

Branch slots are fixed: slot = 4 * shoulder + 2 * elbow + wrist, labelled as in `BRANCH_LABELS`.

Singularity policy (tolerances below; flagged per branch, never hidden):
- wrist, |sin th5| < WRIST_TOL: th4 and th6 are then nearly or wholly not unique. Where they are
  wholly not unique (|sin th5| < EXACT_TOL) th4 keeps its previous value (the reference), as KUKA
  controllers do, the flip slot gets that + pi, and th6 takes the rest of the turn. Elsewhere th4 is
  the exact solution and th5, th6 are solved from Rz(-th4) R36, so every branch reproduces the pose.
- shoulder, C within SHOULDER_TOL of axis 1: th1 follows C's azimuth (exact); exactly on the axis
  (r < EXACT_TOL) th1 keeps its reference value.
- elbow, arm stretched or folded to within ELBOW_TOL rad: the two elbow branches merge.

Residuals (`check=True`) are each branch's FK error, FK evaluated in the wrist-partitioned form: the
wrist centre C(th1..3) plus b6 along axis 6, and the angle between R36(th4..6) and R03^T R. The flip
(th4 + pi, -th5, th6 + pi) has the same R36 sign for sign, so its residual is its partner's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import ModelError

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

SHOULDERS, ELBOWS, WRISTS = ("front", "back"), ("up", "down"), ("noflip", "flip")
BRANCH_LABELS = tuple(f"{s}-{e}-{w}" for s in SHOULDERS for e in ELBOWS for w in WRISTS)
"""The eight IK branches' labels in their fixed slots 0..7: shoulder (front, back), elbow (up, down), wrist
(noflip, flip)."""

WRIST_TOL = 1e-6  # |sin theta5| below this: wrist singular
SHOULDER_TOL = 1e-6  # wrist centre this close to axis 1 [m]: shoulder singular
ELBOW_TOL = 1e-6  # elbow this close to stretched or folded [rad]: elbow singular
EXACT_TOL = 1e-12  # below this the angle is not defined at all: keep the reference value
REACH_TOL = 1e-12  # relative slack on |cos(th3 - phi3)| <= 1 for rounding at the reach boundary

# Elbow sign s in th3 = phi3 + s acos(..), per (shoulder, elbow). "up" puts the elbow above the
# shoulder-wrist line while the wrist centre lies ahead of the shoulder (away from axis 1); the labels
# are a fixed sign of th3 - phi3 per shoulder, which is what keeps a path on one branch.
ELBOW_SIGN = ((-1.0, 1.0), (1.0, -1.0))
_KR5_ALPHA = [math.pi / 2 * k for k in (1, 0, 1, -1, 1, 0)]


@dataclass(frozen=True)
class IKResult:
    """All eight IK branches for a batch of poses (leading shape B).

    Attributes:
        q: (B, 8, 6) joint angles [rad], NaN where the branch does not exist. Joints are the
            2 pi-equivalent inside their limits nearest the reference (or 0) where one exists.
        exists: (B, 8) the branch is a real solution.
        within_limits: (B, 8) it exists and every joint has an equivalent inside its range.
        violations: (B, 8, 6) joint j of the branch has no equivalent inside its range.
        residual_m: (B, 8) FK position error [m], NaN if absent.
        residual_rad: (B, 8) FK orientation error [rad], NaN if absent.
        wrist_singular: (B, 8) the wrist is singular (see module docstring).
        shoulder_singular: (B, 8) the shoulder is singular.
        elbow_singular: (B, 8) the elbow is singular.
        reason: (B,) object array: "" where some branch is usable, else why the pose is unreachable.
    """

    q: Array
    exists: Mask
    within_limits: Mask
    violations: Mask
    residual_m: Array
    residual_rad: Array
    wrist_singular: Mask
    shoulder_singular: Mask
    elbow_singular: Mask
    reason: NDArray[np.object_]

    labels = BRANCH_LABELS

    @property
    def singular(self) -> Mask:
        """(B, 8) any singularity on the branch."""
        out: Mask = self.wrist_singular | self.shoulder_singular | self.elbow_singular
        return out

    @property
    def reachable(self) -> Mask:
        """(B,) some branch exists inside the joint limits."""
        return np.asarray(self.within_limits.any(axis=-1))


def check_kr5_structure(a: Array, b: Array, alpha: Array) -> None:
    """Raise ModelError unless the DH table has the KR5's wrist-partitioned shape this IK solves."""
    a_, b_, alpha_ = (np.asarray(x, dtype=np.float64).tolist() for x in (a, b, alpha))
    zero_a = max(abs(a_[3]), abs(a_[4]), abs(a_[5])) < 1e-12
    zero_b = max(abs(b_[1]), abs(b_[2]), abs(b_[4])) < 1e-12
    twists = all(abs(x - y) <= 1e-12 + 1e-5 * abs(y) for x, y in zip(alpha_, _KR5_ALPHA, strict=True))
    if not (zero_a and zero_b and twists and a_[1] > 0):
        raise ModelError(
            "the closed-form IK needs the KR5's DH shape: a4 = a5 = a6 = 0, b2 = b3 = b5 = 0, "
            "a2 > 0, alpha = (pi/2, 0, pi/2, -pi/2, pi/2, 0)"
        )


def _reason(exists: Mask, violations: Mask, dist: float, shell: tuple[float, float]) -> str:
    """Why a pose with no usable branch is unreachable, in words."""
    if not exists.any():
        return (
            f"outside the reachable shell: the wrist centre is {dist:.4f} m from the shoulder, "
            f"the arm reaches {shell[0]:.4f} .. {shell[1]:.4f} m"
        )
    joints = sorted({j + 1 for k in np.flatnonzero(exists) for j in np.flatnonzero(violations[k])})
    return "reachable only outside the joint limits (joints " + ", ".join(map(str, joints)) + ")"


def reasons(
    exists: Mask,
    violations: Mask,
    within: Mask,
    reach: Array,
    a: Sequence[float] | Array,
    b: Sequence[float] | Array,
) -> NDArray[np.object_]:
    """(n,) "" where some branch is usable, else why the pose is unreachable; a, b: the DH columns
    (a1..a3, b1..b4 are used) [m]."""
    out = np.full(len(exists), "", dtype=object)
    unusable = ~within.any(axis=-1)
    if unusable.any():
        arm_l = math.hypot(a[2], b[3])
        shell = (abs(a[1] - arm_l), a[1] + arm_l)
        for i in np.flatnonzero(unusable):
            out[i] = _reason(exists[i], violations[i], float(reach[i]), shell)
    return out
