"""Choosing one IK branch per step (paper section 2.1.1-2.1.4), and following a path with it.

Criteria, by the names users type:
- `all`: eq. 6, minimum sum of squared deviations of all six joints from the previous angles.
- `first3`: eq. 7, the same over joints 1-3 only (the heavy positioning joints).
- `weighted`: eq. 8, sum over joints 1-3 of (w_i dtheta_i)^2 with w_i proportional to 1/m_i, m_i the
  model's link masses (here w = (1/m_i) / max(1/m_i)).
- `manipulability`: eq. 9, the branch of largest sqrt(det(J J^T)), for the start configuration only
  (the paper: applying it at every step can flip the configuration); later steps then use `all`.
- `linf`: not in the paper: the smallest largest single-joint change, max_i |dtheta_i|.
Deviations are taken on the multi-turn-adjusted angles (each joint's 2 pi-equivalent inside its limits
nearest the previous angle). Ties go to the smaller change of all six joints, then to the lower slot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError

Array = NDArray[np.float64]

CRITERIA = ("all", "first3", "weighted", "manipulability", "linf")


def mass_weights(link_masses: Array) -> Array:
    """Eq. 8 weights for joints 1-3: w_i = (1 / m_i) / max_j (1 / m_j), from masses (6,) [kg]."""
    inv = 1.0 / np.asarray(link_masses[:3], dtype=np.float64)
    out: Array = inv / inv.max()
    return out


def check_criterion(criterion: str) -> str:
    """Return the criterion name if known, else raise InputError listing the known ones."""
    if criterion not in CRITERIA:
        raise InputError(f"unknown selection criterion {criterion!r}; choose one of {', '.join(CRITERIA)}")
    return criterion


def deviation_cost(candidates: Array, q_prev: Array, criterion: str, weights: Array | None = None) -> Array:
    """Cost of moving from q_prev (..., 6) to each candidate (..., k, 6) [rad]: (..., k).

    `manipulability` is not a deviation criterion: for it (after the start) the cost is `all`'s.
    """
    d = candidates - q_prev[..., None, :]
    if criterion in ("all", "manipulability"):
        cost: Array = np.sum(d * d, axis=-1)
    elif criterion == "first3":
        cost = np.sum(d[..., :3] ** 2, axis=-1)
    elif criterion == "weighted":
        if weights is None:
            raise InputError("the weighted criterion needs the link-mass weights")
        cost = np.sum((d[..., :3] * weights) ** 2, axis=-1)
    elif criterion == "linf":
        cost = np.max(np.abs(d), axis=-1)
    else:
        check_criterion(criterion)
    return cost


def pick(cost: Array, usable: NDArray[np.bool_], tiebreak: Array | None = None) -> int:
    """Index of the smallest cost among usable candidates; -1 if none.

    Ties (costs within 1e-12) go to the smallest `tiebreak`, then to the lowest index: `first3` and
    `weighted` ignore joints 4-6, so their two wrist branches tie and the full deviation decides.
    """
    if not usable.any():
        return -1
    masked = np.where(usable, cost, np.inf)
    if tiebreak is not None:
        tied = masked <= masked.min() + 1e-12
        return int(np.argmin(np.where(tied, tiebreak, np.inf)))
    return int(np.argmin(masked))


@dataclass(frozen=True)
class BranchPath:
    """One branch chosen per path sample.

    Attributes:
        q: (N, 6) joint angles [rad], multi-turn adjusted step to step.
        slot: (N,) branch slot 0..7 chosen at each sample (labels in `kr5sim.ik.BRANCH_LABELS`).
        branch_change: (N,) the slot differs from the previous sample's (False at sample 0).
        singular: (N,) the chosen branch is flagged singular at that sample.
    """

    q: Array
    slot: NDArray[np.int_]
    branch_change: NDArray[np.bool_]
    singular: NDArray[np.bool_]
