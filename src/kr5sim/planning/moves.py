"""Paths that mix PTP moves (joint space, `kr5sim.planning.ptp`) with lines and circles: the samples
on a PTP move take its joint trajectory as they are; each run of Cartesian samples goes to the
planner, starting from the configuration the previous run ended in.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.errors import InputError, PlanningError, UnreachableError
from kr5sim.kinematics import KR5
from kr5sim.planning.sampling import Samples

Array = NDArray[np.float64]

BRANCH_JUMP = np.pi / 2  # [rad] a larger step between a Cartesian run and a PTP move is another branch


def runs(samples: Samples) -> list[tuple[bool, NDArray[np.int_]]]:
    """Consecutive samples on PTP moves (True) or on lines and circles (False), as index arrays."""
    assert samples.path is not None
    timed = samples.path.timed[samples.segment]
    cuts = np.flatnonzero(np.diff(timed.astype(np.int8))) + 1
    return [(bool(timed[idx[0]]), idx) for idx in np.split(np.arange(len(timed)), cuts)]


def subset(samples: Samples, idx: NDArray[np.int_]) -> Samples:
    """The samples at indices idx (the same path and rate)."""
    return Samples(
        samples.t[idx],
        samples.s[idx],
        samples.pose[idx],
        samples.velocity[idx],
        samples.segment[idx],
        samples.path,
        samples.rate,
    )


def joint_targets(
    samples: Samples, cartesian: Callable[[Samples, Array | None], Array], q_start: ArrayLike | None
) -> Array:
    """Joint targets (N, 6) [rad] of a path with PTP moves: `cartesian(samples, q_start)` plans each run
    of Cartesian samples from the previous run's last configuration (the first from `q_start`)."""
    path = samples.path
    assert path is not None
    offsets = np.concatenate([[0.0], np.cumsum(path.lengths)])
    q = np.empty((len(samples), 6))
    previous = None if q_start is None else np.asarray(q_start, dtype=np.float64)
    for timed, idx in runs(samples):
        if timed:
            for k in np.unique(samples.segment[idx]):
                on = idx[samples.segment[idx] == k]
                q[on] = path.segments[k].trajectory.at(samples.s[on] - offsets[k])[0]
            _check_continuity(previous, q[idx[0]], int(samples.segment[idx[0]]), int(idx[0]))
        else:
            q[idx] = _in_whole(cartesian, subset(samples, idx), previous, idx)
        previous = q[idx[-1]]
    return q


def _in_whole(
    cartesian: Callable[[Samples, Array | None], Array],
    run: Samples,
    start: Array | None,
    idx: NDArray[np.int_],
) -> Array:
    """A run's plan, its errors' sample indices those of the whole path."""
    try:
        return cartesian(run, start)
    except UnreachableError as exc:
        where = None if exc.index is None else int(idx[exc.index])
        raise UnreachableError(exc.reason, where, exc.pose, exc.pose_text) from None
    except PlanningError as exc:
        raise PlanningError(str(exc).split(": ", 1)[1], int(idx[exc.index])) from None


def _check_continuity(previous: Array | None, first: Array, segment: int, index: int) -> None:
    """PlanningError where the plan arrives at a PTP move on another branch than the move starts from."""
    if previous is None:
        return
    jump = np.abs(first - previous)
    if jump.max() > BRANCH_JUMP:
        joint = int(np.argmax(jump)) + 1
        raise PlanningError(
            f"the plan reaches PTP move {segment} with joint {joint} {np.degrees(jump.max()):.1f} deg away"
            " from where the move starts: the move was resolved on another branch; plan with the"
            " criterion the task was read with (load_path's criterion)",
            index,
        )


FOLLOW_SAMPLES = 200  # samples along a line or circle when carrying the configuration to a PTP move


class Chain:
    """The arm's configuration along a task as it is read, for its PTP moves: the start configuration
    (`criterion` from `q_start`, as the planners take it), carried along the lines and circles by the
    closed-form IK's branch following, then each PTP move's goal."""

    def __init__(
        self,
        robot: KR5 | None,
        tool: str | None,
        criterion: str,
        q_start: ArrayLike | None,
        start: Array,
        override: float | None,
    ) -> None:
        self._robot, self.tool, self.criterion = robot, tool, criterion
        self.q_start, self.start, self.override = q_start, start, override
        self.q: Array | None = None
        self.pending: list[Any] = []

    @property
    def robot(self) -> KR5:
        """The kinematics: the robot given, else a KR5 with the task's tool (made on first use)."""
        if self._robot is None:
            self._robot = KR5(tool=self.tool) if self.tool is not None else KR5()
        return self._robot

    def along(self, segment: Any) -> None:
        """A line or circle the arm travels next."""
        self.pending.append(segment)

    def configuration(self) -> Array:
        """The configuration [rad] at the end of what was read so far."""
        if self.q is None:
            start = None if self.q_start is None else np.asarray(self.q_start, dtype=np.float64)
            self.q = self.robot.follow(self.start[None], start, self.criterion).q[0]
        later = "all" if self.criterion == "manipulability" else self.criterion
        for segment in self.pending:
            poses = segment.evaluate(np.linspace(0.0, segment.length, FOLLOW_SAMPLES))[0]
            self.q = self.robot.follow(poses, self.q, later).q[-1]
        self.pending = []
        assert self.q is not None
        return self.q

    def ptp(self, goal: Array | None, pose: Array | None, branch: str, percent: float | None) -> Any:
        """The PTP segment from here to joint angles `goal` [rad], or to `pose` on `branch`, at the
        override `percent` [%] (this chain's, if it was given one, wins; default 100)."""
        from kr5sim.planning.ptp import ptp, ptp_to_pose  # ruckig, the PTP generator, on first use

        chosen = self.override if self.override is not None else (100.0 if percent is None else percent)
        if not 1 <= chosen <= 100:  # a pendant's override goes down to 1 %
            raise InputError(f"must be a percentage from 1 to 100, got {chosen:g}", arg="override")
        start = self.configuration()
        if goal is not None:
            move = ptp(self.robot, start, goal, chosen / 100.0)
        else:
            assert pose is not None
            move = ptp_to_pose(self.robot, start, pose, branch, chosen / 100.0)
        self.q = move.trajectory.q_goal
        return move
