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

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError, UnreachableError
from kr5sim.geometry.angles import TWO_PI, wrap_angle
from kr5sim.geometry.rotations import describe_pose
from kr5sim.kinematics.ik import IKResult

Array = NDArray[np.float64]

CRITERIA = ("all", "first3", "weighted", "manipulability", "linf")
"""The branch selection criteria: all (the sum of squared joint changes), first3 (joints 1-3), weighted
(joints 1-3 by the eq. 8 link-mass weights), manipulability (eq. 9 at the start) and linf (the largest
joint change)."""


def mass_weights(link_masses: Array) -> Array:
    """Eq. 8 weights for joints 1-3: w_i = (1 / m_i) / max_j (1 / m_j), from masses (6,) [kg]."""
    inv = 1.0 / np.asarray(link_masses[:3], dtype=np.float64)
    out: Array = inv / inv.max()
    return out


def check_criterion(criterion: str) -> str:
    """Return the criterion name if known, else raise InputError listing the known ones.

    Args:
        criterion: a criterion's name (`CRITERIA`)

    Raises:
        InputError: an unknown criterion.
    """
    if not isinstance(criterion, str) or criterion not in CRITERIA:
        raise InputError(f"unknown selection criterion {criterion!r}; choose one of {', '.join(CRITERIA)}")
    return criterion


def criterion_weights(criterion: str, weights: Array | None = None) -> Array | None:
    """Per-joint factors c (6,) with cost = sum_i c_i dtheta_i^2; None for `linf` (a max, not a sum).

    `all` (and `manipulability` after the start): ones; `first3`: ones on joints 1-3; `weighted`:
    w_i^2 on joints 1-3, w the eq. 8 link-mass weights.
    """
    check_criterion(criterion)
    if criterion == "linf":
        return None
    if criterion == "weighted":
        if weights is None:
            raise InputError("the weighted criterion needs the link-mass weights")
        return np.concatenate([np.asarray(weights, dtype=np.float64) ** 2, np.zeros(3)])
    if criterion == "first3":
        return np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    return np.ones(6)


def deviation_cost(candidates: Array, q_prev: Array, criterion: str, weights: Array | None = None) -> Array:
    """Cost of moving from q_prev (..., 6) to each candidate (..., k, 6) [rad]: (..., k)."""
    d = candidates - q_prev[..., None, :]
    factors = criterion_weights(criterion, weights)
    cost: Array = np.max(np.abs(d), axis=-1) if factors is None else (d * d) @ factors
    return cost


def pick(cost: Array, usable: NDArray[np.bool_], tiebreak: Array | None = None) -> int:
    """Index of the smallest cost among usable candidates; -1 if none.

    Ties (costs within 1e-12) go to the smallest `tiebreak`, then to the lowest index: `first3` and
    `weighted` ignore joints 4-6, so their two wrist branches tie and the full deviation decides.
    """
    masked = np.where(usable, cost, np.inf)
    best = masked.min()
    if best == np.inf:
        return -1
    tied = masked <= best + 1e-12
    if tiebreak is None or np.count_nonzero(tied) == 1:
        return int(np.argmax(tied))
    return int(np.argmin(np.where(tied, tiebreak, np.inf)))


def pick_deviation(d: Array, usable: NDArray[np.bool_], factors: Array | None) -> int:
    """`pick` for joint changes d (k, 6) [rad] under `criterion_weights` factors, tie-broken by `all`."""
    sq = d * d
    cost = np.abs(d).max(axis=-1) if factors is None else sq @ factors
    return pick(cost, usable, sq.sum(axis=-1))


@dataclass(frozen=True)
class BranchPath:
    """One branch chosen per path sample.

    Attributes:
        q: (N, 6) joint angles [rad], multi-turn adjusted step to step.
        slot: (N,) branch slot 0..7 chosen at each sample (labels in `kr5sim.kinematics.ik.BRANCH_LABELS`).
        branch_change: (N,) the slot differs from the previous sample's (False at sample 0).
        singular: (N,) the chosen branch is flagged singular at that sample.
    """

    q: Array
    slot: NDArray[np.int_]
    branch_change: NDArray[np.bool_]
    singular: NDArray[np.bool_]


TABLE_BLOCK = 1024  # samples per block of the successor table: about 10 kB of work arrays per sample, 10 MB


def _best_successors(
    base: Array, usable: NDArray[np.bool_], turns: NDArray[np.intp], factors: Array | None
) -> NDArray[np.int_]:
    """For every sample k >= 1 and branch i at k - 1, the branch j the criterion picks at k: (N - 1, 8).

    Multi-turn joints move by their wrapped change (the nearest equivalent), limits ignored: the
    caller checks the limits of the branch it takes. -1 where no branch is usable. Computed batch-last
    (joint, from i, to j, sample) in blocks of samples, so long paths need little memory.
    """
    angles = np.ascontiguousarray(base.transpose(2, 1, 0))  # (6, 8, N)
    usable_t = usable.T  # (8, N)
    out = np.empty((len(base) - 1, 8), dtype=np.int_)
    for lo in range(0, len(base) - 1, TABLE_BLOCK):
        hi = min(lo + TABLE_BLOCK, len(base) - 1)
        d = angles[:, None, :, lo + 1 : hi + 1] - angles[:, :, None, lo:hi]  # (6, from i, to j, block)
        d[turns] = wrap_angle(d[turns])
        sq = d * d
        cost = np.abs(d).max(axis=0) if factors is None else np.tensordot(factors, sq, axes=1)
        cost = np.where(usable_t[None, :, lo + 1 : hi + 1], cost, np.inf)  # also masks NaN (absent branches)
        best = cost.min(axis=1, keepdims=True)
        tied = cost <= best + 1e-12
        choice = np.argmin(np.where(tied, sq.sum(axis=0), np.inf), axis=1)  # (from i, block)
        choice[np.isinf(best[:, 0])] = -1
        out[lo:hi] = choice.T
    return out


def _unreachable(res: IKResult, k: int, poses: Array) -> UnreachableError:
    reason = res.reason[k] or "no branch inside the joint limits"
    return UnreachableError(reason, k, poses[k], describe_pose(poses[k]))


def follow_branches(
    res: IKResult,
    poses: Array,
    q_start: Array | None,
    criterion: str,
    weights: Array,
    limits: Array,
    resolve: Callable[[int, Array], IKResult],
    manipulability: Callable[[Array], Array],
) -> tuple[Array, NDArray[np.int_]]:
    """Choose one branch per sample of a solved path: joint angles (N, 6) [rad] and slots (N,).

    Args:
        res: `IKResult` of the N poses, solved without a reference.
        poses: the (N, 4, 4) poses, for error messages.
        q_start: the configuration before sample 0, or None to pick sample 0 by eq. 9.
        criterion, weights: the selection criterion and the eq. 8 weights.
        limits: (6, 2) joint limits [rad].
        resolve: re-solves sample k holding the previous angles (used where angles are undefined).
        manipulability: the eq. 9 measure of joint angles (..., 6).

    The step from sample k - 1 to k is looked up in a table computed for all branch pairs at once;
    a step is worked out on its own where the table does not apply: at the start, at and after
    singular samples (angles held from the previous step), and where a multi-turn joint's nearest
    equivalent leaves its range (the farther one is then the candidate, at a higher cost).
    """
    follower = _Follower(res, poses, criterion, weights, limits, resolve)
    n = len(res.q)
    q_out, slots = np.empty((n, 6)), np.empty(n, dtype=np.int_)
    if q_start is None:  # eq. 9 at the start only
        usable = res.within_limits[0]
        slot = pick(-manipulability(np.where(usable[:, None], res.q[0], 0.0)), usable)
        if slot < 0:
            raise _unreachable(res, 0, poses)
        q_out[0], slots[0] = res.q[0, slot], slot
    else:
        slots[0], q_out[0] = follower.exact_step(0, q_start)
    k = 1
    while k < n:
        k += follower.follow_table(k, q_out, slots)
        if k == n:
            break
        # a step the table does not cover: singular, a dead end, or a joint leaving its range
        slots[k], q_out[k] = follower.exact_step(k, q_out[k - 1])
        k += 1
    return q_out, slots


class _Follower:
    """The state `follow_branches` works with: the solved samples, the multi-turn joints and the
    table of each branch's best successor."""

    def __init__(
        self,
        res: IKResult,
        poses: Array,
        criterion: str,
        weights: Array,
        limits: Array,
        resolve: Callable[[int, Array], IKResult],
    ) -> None:
        lo, hi = limits[:, 0], limits[:, 1]
        self.res, self.poses, self.resolve = res, poses, resolve
        self.turns = np.flatnonzero(hi - lo >= TWO_PI)  # A4, A6: two equivalents of most angles in range
        self.lo_t, self.hi_t = lo[self.turns], hi[self.turns]
        self.base = res.q  # ik() has already put every single-turn joint on its only equivalent in range
        self.single_ok = res.exists & ~np.delete(res.violations, self.turns, axis=-1).any(axis=-1)
        self.factors = criterion_weights(criterion, weights)
        self.undefined = np.asarray((res.wrist_singular | res.shoulder_singular).any(axis=-1))
        n = len(self.base)
        self.next_slot = (
            _best_successors(self.base, self.single_ok, self.turns, self.factors).tolist() if n > 1 else []
        )

    def exact_step(self, k: int, prev: Array) -> tuple[int, Array]:
        """The criterion's branch at sample k from the angles `prev`, worked out on its own."""
        turns = self.turns
        if self.undefined[k]:  # angles may be undefined here: solve again holding prev
            again = self.resolve(k, prev)
            cand, usable = again.q, again.within_limits
        else:
            cand = self.base[k].copy()
            turned = cand[:, turns]
            turned += TWO_PI * np.round((prev[turns] - turned) / TWO_PI)
            turned -= TWO_PI * (turned > self.hi_t)
            turned += TWO_PI * (turned < self.lo_t)
            cand[:, turns] = turned
            usable = self.single_ok[k] & ((turned >= self.lo_t) & (turned <= self.hi_t)).all(axis=-1)
        slot = pick_deviation(cand - prev, usable, self.factors)
        if slot < 0:
            raise _unreachable(self.res, k, self.poses)
        return slot, cand[slot]

    def follow_table(self, k: int, q_out: Array, slots: NDArray[np.int_]) -> int:
        """Fill samples k, k + 1, ... from the table while it applies; returns how many were filled.

        The table applies from sample k - 1 on until a singular sample or a dead end; the multi-turn
        joints are then put on the equivalents nearest step to step, up to the first one outside its
        range.
        """
        undefined, next_slot, base, turns = self.undefined, self.next_slot, self.base, self.turns
        n = len(base)
        if undefined[k - 1] or undefined[k]:
            return 0
        run = [int(slots[k - 1])]
        end = k
        while end < n and not undefined[end] and next_slot[end - 1][run[-1]] >= 0:
            run.append(next_slot[end - 1][run[-1]])
            end += 1
        steps, taken = np.arange(k, end), np.array(run)
        rows = base[steps, taken[1:]]
        on_base = rows[:, turns]
        moves = wrap_angle(np.diff(base[np.arange(k - 1, end), taken][:, turns], axis=0))
        turned = q_out[k - 1, turns] + np.cumsum(moves, axis=0)
        turned = on_base + TWO_PI * np.round((turned - on_base) / TWO_PI)
        outside = ~((turned >= self.lo_t) & (turned <= self.hi_t)).all(axis=-1)
        m = int(np.argmax(outside)) if outside.any() else len(steps)
        rows[:, turns] = turned
        q_out[k : k + m], slots[k : k + m] = rows[:m], taken[1 : m + 1]
        return m
