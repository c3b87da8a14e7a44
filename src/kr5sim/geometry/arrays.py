"""Checks of array inputs: shapes and finiteness (`as_array`), rotation matrices (`check_rotation`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError

Array = NDArray[np.float64]

_BLOCK = 65536  # matrices per block in the batched rotation check (a few MB of work arrays)


def as_array(x: ArrayLike, last_shape: tuple[int, ...], name: str) -> Array:
    """Return `x` as a float array whose trailing axes are `last_shape`; reject NaN and inf.

    Args:
        x: the input (anything numpy reads as floats)
        last_shape: the required trailing axes, e.g. (4, 4)
        name: what `x` is, for the error message

    Raises:
        InputError: not numbers, the wrong trailing shape, or NaN/inf.
    """
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(
            f"{name} must be numbers of shape (..., {', '.join(map(str, last_shape))}), got {_short(x)}"
        ) from None
    n = len(last_shape)
    if arr.ndim < n or arr.shape[arr.ndim - n :] != last_shape:
        want = "(..., " + ", ".join(map(str, last_shape)) + ")"
        raise InputError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} contains NaN or inf: {arr.tolist() if arr.size <= 16 else '...'}")
    return arr


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_rotation(rot: Array, name: str, tol: float = 1e-6) -> Array:
    """`rot` (..., 3, 3) if every matrix is a rotation (orthonormal to `tol`, determinant +1), else
    InputError giving the deviation.

    Args:
        rot: rotation matrices (..., 3, 3)
        name: what `rot` is, for the error message
        tol: largest |R^T R - I| entry accepted

    Raises:
        InputError: not orthonormal to `tol`, or a reflection.
    """
    deviation, det = _rotation_defects(rot)
    if deviation > tol:
        raise InputError(
            f"{name} is not a rotation: |R^T R - I| reaches {deviation:.3g} (at most {tol:g}); orthonormalise"
            " it or build the pose with make_pose / vector_to_pose"
        )
    if det < 0:
        raise InputError(f"{name} is a reflection (det R = -1), not a rotation")
    return rot


def _rotation_defects(rot: Array) -> tuple[float, float]:
    """Largest |R^T R - I| entry and smallest det R over matrices (..., 3, 3); (0, 1) if none.

    Computed on the nine entries as rows over the batch (in blocks), where a batched matmul and det
    would cost several times more; one matrix goes through plain floats.
    """
    if rot.ndim == 2:
        gram, det = _gram_and_det(*rot.ravel().tolist())
        return max(map(abs, gram)), det
    deviation, det = 0.0, 1.0
    flat = np.reshape(rot, (-1, 9))
    for start in range(0, len(flat), _BLOCK):
        gram, dets = _gram_and_det(*np.ascontiguousarray(flat[start : start + _BLOCK].T))
        deviation = max(deviation, float(np.abs(np.stack(gram)).max()))
        det = min(det, float(dets.min()))
    return deviation, det


def _gram_and_det(x0: Any, y0: Any, z0: Any, x1: Any, y1: Any, z1: Any, x2: Any, y2: Any, z2: Any) -> Any:  # noqa: PLR0913  (the nine entries of a batch of 3x3 matrices, element-wise)
    """The six distinct entries of R^T R - I and det R, from R's entries in row-major order
    (floats, or arrays over a batch); x, y, z are R's columns."""
    gram = (
        x0 * x0 + x1 * x1 + x2 * x2 - 1.0,
        y0 * y0 + y1 * y1 + y2 * y2 - 1.0,
        z0 * z0 + z1 * z1 + z2 * z2 - 1.0,
        x0 * y0 + x1 * y1 + x2 * y2,
        x0 * z0 + x1 * z1 + x2 * z2,
        y0 * z0 + y1 * z1 + y2 * z2,
    )
    return gram, x0 * (y1 * z2 - y2 * z1) + x1 * (y2 * z0 - y0 * z2) + x2 * (y0 * z1 - y1 * z0)
