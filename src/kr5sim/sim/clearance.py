"""Collisions of plans and of runs, with MuJoCo's collision detection (`kr5sim.sim.collisions`).

A plan: each sample's closest distance between the arm's collision geoms (and the tool's, a capsule
from the flange to the TCP; a payload has none) and the floor, the task's obstacles and the arm
itself, over the sample and the joint-space steps from the one before (at most `SUBSTEP_RAD` on any
joint: the motion between the ticks is checked too) (`check_plan`); a CollisionError names the first
sample that collides (its distance below the clearance margin), unless allowed.

A run: the simulated arm touches what the plan comes near. The contacts of a physics step are looked
up (`ContactWatch`, on a scratch MjData at the step's state) where the plan's clearance at its tick
(or the next) is below `SCREEN_MM` plus three times the step's TCP tracking error plus its largest
joint error over a 1 m lever, and counted, with the deepest
penetration and the largest normal force, in the log; a run whose arm makes contact stops with
"collision: A hits B at t = ..., depth ... mm, force ... N" unless contacts are allowed. Elsewhere
the arm is too far from anything to touch it, and nothing is checked (no cost on a clear path).
"""

from __future__ import annotations

import os
import tempfile
import weakref
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from kr5sim.checks import real
from kr5sim.errors import CollisionError, InputError
from kr5sim.files import naming
from kr5sim.planning import Plan
from kr5sim.sim.collisions import (
    CollisionChecker,
    CollisionReport,
    contacts,
    describe,
    first_collision,
    obstacles_of,
)

Array = NDArray[np.float64]

SCREEN_MM = 20.0  # [mm] a step is checked where the plan's clearance is below this (+ 3 x its error)
"""A step's contacts are looked up where the plan's clearance is below this (plus 3 x its error) [mm]."""
LEVER_MM = 1000.0  # [mm/rad] a joint's error moves the links this much per radian, at most (the reach)
SUBSTEP_RAD = 0.005  # [rad] a plan is checked between its samples too, at steps of at most this
BLOCK = 4096  # samples per block of a plan's collision screen
SPILL_SAMPLES = 16384  # a plan's per-pair distances beyond this many samples go to a temporary file


def tool_frame6(planned: Plan) -> Array:
    """The plan's TCP in frame 6 (4, 4) [m]."""
    frame: Array = planned.tool.frame6
    return frame


_REPORTS: dict[tuple[int, float], tuple[weakref.ref[Plan], CollisionReport]] = {}


def _forget(key: tuple[int, float]) -> Callable[[weakref.ref[Plan]], None]:
    """A weak reference's callback: drop the plan's report (and its spilled file) when the plan goes."""

    def drop(ref: weakref.ref[Plan]) -> None:
        entry = _REPORTS.get(key)
        if entry is not None and entry[0] is ref:
            del _REPORTS[key]

    return drop


def plan_clearance(planned: Plan, margin_mm: float = 0.0) -> CollisionReport:
    """Each sample's closest distance [m] and pair, against the path's obstacles, the floor and the
    arm itself, over the sample and the motion from the previous one, with a margin [mm]. Kept per
    plan and margin while the plan lives (a plan checked, then simulated, is measured once).

    Args:
        planned: the plan
        margin_mm: the clearance margin [mm], >= 0
    """
    margin = real(margin_mm, "clearance_mm") * 1e-3
    if margin < 0:
        raise InputError(f"must be >= 0 mm, got {margin_mm:g}", arg="clearance_mm")
    key = (id(planned), margin)
    hit = _REPORTS.get(key)
    if hit is not None and hit[0]() is planned:
        return hit[1]
    obstacles = obstacles_of(planned.samples.path)
    report = _between(CollisionChecker(tool_frame6(planned), obstacles, margin), planned.q)
    if len(_REPORTS) >= 64:
        _REPORTS.clear()
    _REPORTS[key] = (weakref.ref(planned, _forget(key)), report)
    return report


def _between(checker: CollisionChecker, q: Array) -> CollisionReport:
    """The checker's report per sample, each sample's the closest over it and the straight joint-space
    steps from the previous sample (the servos follow that line with `linear` interpolation): where
    the arm moves less than the clearance at both ends (its largest joint step over a `LEVER_MM`
    lever, plus the margin), nothing can come between and the step is not checked; elsewhere it is,
    at `SUBSTEP_RAD` steps.

    Samples go through in blocks of `BLOCK`; the per-pair distances of more than `SPILL_SAMPLES`
    samples go to an unnamed temporary file, which the report's `distances` maps (memory only where
    read)."""
    n = len(q)
    distance = np.empty(n)
    pair: NDArray[np.str_] | None = None
    last: Array = np.empty(0)  # the last block's last sample's own distance
    with _PerPair(n, len(checker.pairs)) as distances:
        for lo in range(0, n, BLOCK):
            hi = min(lo + BLOCK, n)
            block = checker.check(q[lo:hi])
            if pair is None:
                pair = np.empty(n, dtype=block.pair.dtype)
            distance[lo:hi], pair[lo:hi], rows = block.distance, block.pair, block.distances
            first = max(lo - 1, 0)  # the step into this block's first sample starts in the last block
            own = np.append(last, block.distance)  # samples first..hi's own, before the steps' checks
            ends = np.minimum(own[:-1], own[1:])
            move = np.abs(np.diff(q[first:hi], axis=0)).max(axis=1, initial=0.0) * LEVER_MM * 1e-3
            for k in np.flatnonzero(ends < move + checker.margin) + first:
                steps = max(2, int(np.ceil(np.abs(q[k + 1] - q[k]).max() / SUBSTEP_RAD)))
                inside = checker.check(q[k] + np.outer(np.arange(1, steps) / steps, q[k + 1] - q[k]))
                j = int(np.argmin(inside.distance))
                if inside.distance[j] < distance[k + 1]:
                    distance[k + 1], pair[k + 1], rows[k + 1 - lo] = (
                        inside.distance[j],
                        inside.pair[j],
                        inside.distances[j],
                    )
            last = block.distance[-1:]
            distances.put(lo, rows)
        per_pair = distances.array()
    assert pair is not None or n == 0
    return CollisionReport(
        distance,
        np.empty(0, dtype=np.str_) if pair is None else pair,
        distance < checker.margin,
        per_pair,
        checker.pairs,
        checker.margin,
    )


class _PerPair:
    """The per-pair distances (n, p) [m] of a plan's samples, put a block at a time: in memory for up
    to `SPILL_SAMPLES` samples, else in an unnamed temporary file in the system's temporary folder."""

    def __init__(self, n: int, p: int) -> None:
        self.shape = (n, p)
        self.memory = np.empty(self.shape) if n <= SPILL_SAMPLES else None
        self.file: IO[bytes] | None = None
        self.folder = Path(tempfile.gettempdir())

    def __enter__(self) -> _PerPair:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.file is not None:
            self.file.close()  # the array mapping it keeps its rows

    def put(self, start: int, rows: Array) -> None:
        """Rows start.. of the array."""
        if self.memory is not None:
            self.memory[start : start + len(rows)] = rows
            return
        with naming(self.folder / "kr5sim's temporary plan distances"):
            if self.file is None:
                self.file = tempfile.TemporaryFile(dir=self.folder)
            os.pwrite(self.file.fileno(), np.ascontiguousarray(rows).tobytes(), start * self.shape[1] * 8)

    def array(self) -> Array:
        """The whole array: in memory, or (copy-on-write) mapping the file."""
        if self.memory is not None:
            return self.memory
        if self.file is None or self.shape[1] == 0:
            return np.empty(self.shape)
        mapped = np.memmap(self.file, np.float64, "c", 0, self.shape)
        out: Array = mapped.view(np.ndarray)  # a plain array; the mapping lives as its base
        return out


def check_plan(planned: Plan, margin_mm: float = 0.0, allow: bool = False) -> CollisionReport:
    """`plan_clearance`, and a CollisionError at the first sample closer than the margin unless
    `allow`.

    Args:
        planned: the plan
        margin_mm: the clearance margin [mm], >= 0
        allow: report collisions instead of raising

    Raises:
        CollisionError: at the first sample closer than the margin (unless `allow`).
    """
    report = plan_clearance(planned, margin_mm)
    k = first_collision(report)
    if k is not None and not allow:
        what = describe(report, k).partition(": ")[2]
        kind = "collision" if report.distance[k] < 0 else "too close"
        raise CollisionError(
            f"{kind} at t = {planned.samples.t[k]:.3f} s: {what}; move the path (or the obstacle)"
            " away, lower the clearance margin (clearance_mm), or allow it (allow_collision)",
            k,
            float(planned.samples.t[k]),
        )
    return report


def summary(report: CollisionReport, planned: Plan) -> dict[str, Any]:
    """The plan's clearance for summaries: the closest distance [mm], its pair, sample and time, the
    colliding samples and the margin [mm].

    Args:
        report: the plan's `plan_clearance`
        planned: the plan
    """
    k = int(np.argmin(report.distance))
    hits = np.flatnonzero(report.colliding)
    return {
        "clearance_mm": float(report.distance[k] * 1e3),
        "closest_pair": str(report.pair[k]),
        "closest_sample": k,
        "closest_t_s": float(planned.samples.t[k]),
        "colliding_samples": int(hits.size),
        "first_colliding_sample": int(hits[0]) if hits.size else None,
        "margin_mm": report.margin * 1e3,
    }


class ContactWatch:
    """The contacts of a run's steps near what its plan comes near (see the module).

    Args:
        model: the simulated scene
        clearance_m: the plan's clearance per sample (n,) [m]
        allow: count contacts and go on instead of stopping the run
    """

    def __init__(self, model: mujoco.MjModel, clearance_m: Array, allow: bool) -> None:
        self.model, self.data = model, mujoco.MjData(model)
        self.clearance_mm, self.allow = clearance_m * 1e3, allow
        self.first: dict[str, Any] | None = None
        self.worst: dict[str, Any] | None = None
        self.steps = 0
        self.pending: list[tuple[int, float, str, float, float]] = []  # the last chunk's, until `keep`

    def look(self, chunk: dict[str, Any], err_mm: Array) -> tuple[dict[str, Array], int | None, str | None]:
        """The chunk's contact columns (count, deepest [mm], largest force [N]) and the first step in
        contact with its message (None if there is none, or contacts are allowed).

        Args:
            chunk: the simulated chunk's columns (its steps' state and tick)
            err_mm: the chunk's TCP tracking error per step (m,) [mm]
        """
        n = len(chunk["t"])
        count, depth, force = np.zeros(n), np.zeros(n), np.zeros(n)
        lag = np.abs(chunk["q"] - chunk["q_cmd"]).max(axis=1) * LEVER_MM  # links off their plan [mm]
        ticks = np.asarray(chunk["tick"])
        plan_near = np.minimum(
            self.clearance_mm[ticks], self.clearance_mm[np.minimum(ticks + 1, len(self.clearance_mm) - 1)]
        )
        near = plan_near < SCREEN_MM + 3.0 * err_mm + lag
        stop: tuple[int, str] | None = None
        self.pending = []
        for k in np.flatnonzero(near):
            found = self._contacts(chunk, int(k))
            if not found:
                continue
            a, b, deepest, _ = max(found, key=lambda c: c[2])
            count[k], depth[k], force[k] = len(found), deepest * 1e3, max(c[3] for c in found)
            self.pending.append((int(k), float(chunk["t"][k]), f"{a}/{b}", depth[k], force[k]))
            if stop is None:
                when = f"t = {chunk['t'][k]:.3f} s"
                stop = (
                    int(k),
                    f"collision: {a} hits {b} at {when}, depth {depth[k]:.1f} mm, force {force[k]:.0f} N",
                )
        columns = {"contacts": count, "contact_depth_mm": depth, "contact_force_n": force}
        if stop is None or self.allow:
            return columns, None, None
        return columns, stop[0], stop[1]

    def _contacts(self, chunk: dict[str, Any], k: int) -> list[tuple[str, str, float, float]]:
        d = self.data
        d.qpos[:], d.qvel[:], d.ctrl[:] = chunk["q"][k], chunk["qdot"][k], chunk["ctrl"][k]
        mujoco.mj_forward(self.model, d)
        return contacts(self.model, d)

    def keep(self, end: int) -> None:
        """Count the last chunk's contacts at its steps before `end` (the run stops there).

        Args:
            end: the step index in the chunk the run stops at
        """
        for k, t, pair, depth_mm, force_n in self.pending:
            if k >= end:
                continue
            self.steps += 1
            event = {"t_s": t, "pair": pair, "depth_mm": depth_mm, "force_n": force_n}
            if self.first is None:
                self.first = event
            if self.worst is None or force_n > self.worst["force_n"]:
                self.worst = event
        self.pending = []

    def summary(self) -> dict[str, Any]:
        """The run's contacts: steps in contact, the first and the worst (by force)."""
        return {"steps": self.steps, "first": self.first, "worst": self.worst}
