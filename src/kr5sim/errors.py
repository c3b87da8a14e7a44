"""Exceptions raised by kr5sim. Every error raised on purpose derives from `Kr5simError`."""

from __future__ import annotations


class Kr5simError(Exception):
    """Root of all kr5sim errors; catch this to handle any of them."""


class InputError(Kr5simError, ValueError):
    """An argument has the wrong shape, is not finite, or is out of its allowed range."""


class ModelError(Kr5simError):
    """The MJCF model is missing or does not follow the DH conventions kr5sim relies on."""


class UnreachableError(Kr5simError):
    """A pose (or a path sample) has no IK branch inside the joint limits.

    Attributes:
        reason: why, in words (outside the reachable shell, or which joints leave their limits).
        index: the path sample's index, or None for a single pose.
    """

    def __init__(self, reason: str, index: int | None = None, pose: object = None) -> None:
        self.reason, self.index, self.pose = reason, index, pose
        where = "pose" if index is None else f"path sample {index}"
        if index is not None and pose is not None:
            where += f" ({_pose_text(pose)})"
        super().__init__(f"{where} is unreachable: {reason}")


class PlanningError(Kr5simError):
    """A planner cannot continue at a path sample (for example, a singular Jacobian).

    Attributes:
        index: the path sample's index.
    """

    def __init__(self, message: str, index: int) -> None:
        self.index = index
        super().__init__(f"path sample {index}: {message}")


def _pose_text(pose: object) -> str:
    """'position (x, y, z) m, ZYZ (phi, theta, psi) deg' of a (4, 4) pose, or '?'."""
    from kr5sim.rotations import pose_to_vector  # rotations imports this module

    try:
        vec = pose_to_vector(pose)  # type: ignore[arg-type]
    except (Kr5simError, TypeError, ValueError):
        return "?"
    xyz = ", ".join(f"{v:.4f}" for v in vec[:3])
    zyz = ", ".join(f"{v:.2f}" for v in vec[3:] * 180.0 / 3.141592653589793)
    return f"position ({xyz}) m, ZYZ ({zyz}) deg"
