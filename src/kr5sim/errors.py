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
        super().__init__(f"{where} is unreachable: {reason}")
