"""Planners: joint targets for path samples, from the closed-form IK or from the Jacobian.

- `analytic` (paper section 2.1): the closed-form IK at every sample, one branch chosen per step by a
  selection criterion (`kr5sim.kinematics.CRITERIA`), A4/A6 kept on the 2 pi-equivalent nearest the
  last step.
- `jacobian`, `pinv`, `clik`: step by step on the Jacobian (`kr5sim.planning.jacobian`).

Every planner returns a `Plan` (`kr5sim.planning.diagnostics`).
"""

from __future__ import annotations

import functools
import inspect
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import instance, real, text
from kr5sim.errors import InputError, PlanningError, UnreachableError
from kr5sim.geometry import as_array
from kr5sim.kinematics import KR5, check_criterion
from kr5sim.planning import moves
from kr5sim.planning.diagnostics import Plan, finish
from kr5sim.planning.jacobian import plan_clik, plan_jacobian, plan_pinv
from kr5sim.planning.sampling import Samples, blocks

Array = NDArray[np.float64]

PLANNERS = ("analytic", "jacobian", "pinv", "clik")
"""The planners of `plan`: analytic (closed-form IK), jacobian (eq. 14), pinv (eq. 15), clik (closed-loop
IK)."""
MAX_ERROR_MM = 100.0  # a plan whose own error exceeds this has not followed the path (the sim's limit too)
"""A plan whose own position error exceeds this has not followed the path [mm] (`plan`'s default)."""


def plan(
    robot: KR5,
    samples: Samples,
    planner: str = "analytic",
    criterion: str = "all",
    q_start: ArrayLike | None = None,
    max_error_mm: float | None = MAX_ERROR_MM,
    **options: Any,
) -> Plan:
    """Run one of `PLANNERS` on the samples; `options` go to it (see the plan_* functions).

    Args:
        robot: the arm (its tool's TCP follows the path)
        samples: the path samples (`sample`)
        planner: one of `PLANNERS`: analytic, jacobian, pinv, clik
        criterion: the analytic planner's branch selection criterion (`CRITERIA`); the Jacobian
            planners use it for their start only
        q_start: the configuration the arm starts from (6,) [rad]; None: `home`
        max_error_mm: PlanningError where the planner's own position error exceeds this [mm] (an
            open-loop planner off a path it cannot follow); None keeps any plan.
        **options: the planner's own options: pinv's `null_gain` [rad/m] and `task` ("position" or
            "pose"), clik's `iterations` (>= 1)
    """
    instance(robot, KR5, "robot")
    instance(samples, Samples, "samples", "from kr5sim.sample")
    text(planner, "planner", PLANNERS)
    if max_error_mm is not None:
        max_error_mm = real(max_error_mm, "max_error_mm", positive=True)
    try:
        if samples.path is not None and samples.path.timed.any():  # PTP moves among the lines
            tic = time.perf_counter()

            def cartesian(run: Samples, start: Array | None) -> Array:
                return _dispatch(robot, run, planner, criterion, start, options).q

            q = moves.joint_targets(samples, cartesian, q_start)
            result = finish(robot, planner, criterion, samples, q, time.perf_counter() - tic)
        else:
            result = _dispatch(robot, samples, planner, criterion, q_start, options)
    except UnreachableError as exc:
        if robot.tool.axial:
            raise
        hint = f"; the path's poses are those of tool {robot.tool.name!r}'s TCP, with its axes"
        raise UnreachableError(exc.reason + hint, exc.index, exc.pose, exc.pose_text) from None
    _check_error(result, max_error_mm)
    return result


def _dispatch(
    robot: KR5,
    samples: Samples,
    planner: str,
    criterion: str,
    q_start: ArrayLike | None,
    options: dict[str, Any],
) -> Plan:
    """One planner on samples of lines and circles."""
    if planner == "analytic":
        _check_options(planner, plan_analytic, options)
        return plan_analytic(robot, samples, criterion, q_start, **options)
    start = start_configuration(robot, samples, criterion, q_start)
    run = {"jacobian": plan_jacobian, "pinv": plan_pinv, "clik": plan_clik}[planner]
    _check_options(planner, run, options)
    return run(robot, samples, start, **options)


def _check_error(result: Plan, max_error_mm: float | None) -> None:
    """PlanningError at the first sample where the plan's own error exceeds `max_error_mm`."""
    over = result.pos_error * 1e3 > (np.inf if max_error_mm is None else max_error_mm)
    if over.any():
        k = int(np.argmax(over))
        raise PlanningError(
            f"the {result.planner} planner's own error is {result.pos_error[k] * 1e3:.4g} mm here (at most"
            f" {result.pos_error.max() * 1e3:.4g} mm; limit {max_error_mm:g} mm): the path leaves what it can"
            " follow (out of reach, through a singularity, or in too few steps); to keep the plan anyway,"
            " raise max_error_mm"
            " (or pass None)",
            k,
        )


@functools.cache
def _options_of(fn: Any) -> list[str]:
    """The options a planner function takes: its parameters but the ones `plan` fills."""
    fixed = ("robot", "samples", "q_start", "criterion")
    return [p for p in inspect.signature(fn).parameters if p not in fixed]


def _check_options(planner: str, fn: Any, options: dict[str, Any]) -> None:
    """InputError naming an option the planner does not take."""
    taken = _options_of(fn)
    unknown = sorted(set(options) - set(taken))
    if unknown:
        offer = ", ".join(taken) or "none"
        raise InputError(f"planner {planner!r} takes no option {unknown[0]!r} (its options: {offer})")


def start_configuration(
    robot: KR5, samples: Samples, criterion: str = "all", q_start: ArrayLike | None = None
) -> Array:
    """The Jacobian planners' start: the analytic branch at the first sample that `criterion` picks
    from `q_start` (default `home`; eq. 9 for manipulability), so that the start is on the path.

    Args:
        robot: the arm
        samples: the path samples (the first is used)
        criterion: the branch selection criterion (`CRITERIA`)
        q_start: the configuration the arm starts from (6,) [rad]; None: `home`
    """
    start = None if q_start is None else as_array(q_start, (6,), "q_start")
    first: Array = robot.follow(samples.pose[:1], start, criterion).q[0].copy()
    return first


def plan_analytic(
    robot: KR5, samples: Samples, criterion: str = "all", q_start: ArrayLike | None = None
) -> Plan:
    """Closed-form IK per sample with one branch chosen per step (see `KR5.follow`).

    The path goes through `KR5.follow` in `blocks` of samples, each from the previous block's last
    angles: the eight branches are held for one block at a time, not for the whole path, and the
    branches are those of one call (the step into a block is the criterion's, as within one).
    """
    check_criterion(criterion)
    tic = time.perf_counter()
    n = len(samples)
    q, slot, singular = np.empty((n, 6)), np.empty(n, dtype=np.int_), np.empty(n, dtype=bool)
    start = q_start
    for part in blocks(n):
        try:
            path = robot.follow(samples.pose[part], start, criterion)
        except UnreachableError as exc:  # its index is the block's
            index = None if exc.index is None else exc.index + part.start
            raise UnreachableError(exc.reason, index, exc.pose, exc.pose_text) from None
        q[part], slot[part], singular[part] = path.q, path.slot, path.singular
        start = q[part][-1]
    elapsed = time.perf_counter() - tic
    return finish(robot, "analytic", criterion, samples, q, elapsed, slot, singular)
