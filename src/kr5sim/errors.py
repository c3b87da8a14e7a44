"""Exceptions raised by kr5sim. Every error raised on purpose derives from `Kr5simError`."""

from __future__ import annotations


class Kr5simError(Exception):
    """Root of all kr5sim errors; catch this to handle any of them."""


class InputError(Kr5simError, ValueError):
    """An argument has the wrong shape, is not finite, or is out of its allowed range."""


class ModelError(Kr5simError):
    """The MJCF model is missing or does not follow the DH conventions kr5sim relies on."""
