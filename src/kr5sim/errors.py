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
            where += f" (position {_position_text(pose)} m)"
        super().__init__(f"{where} is unreachable: {reason}")


class PlanningError(Kr5simError):
    """A planner cannot continue at a path sample (for example, a singular Jacobian).

    Attributes:
        index: the path sample's index.
    """

    def __init__(self, message: str, index: int) -> None:
        self.index = index
        super().__init__(f"path sample {index}: {message}")


def _position_text(pose: object) -> str:
    try:
        return "(" + ", ".join(f"{float(pose[i][3]):.4f}" for i in range(3)) + ")"  # type: ignore[index]
    except (TypeError, IndexError, ValueError):
        return "?"
