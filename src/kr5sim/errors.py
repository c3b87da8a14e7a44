"""Every exception and warning kr5sim raises on purpose; this module imports nothing from the package.

`Kr5simError` is the root: catch it to handle any of them. Messages speak of the library's
arguments and values (`log_path`, `camera`); the command line maps those names to its flags.
"""

from __future__ import annotations

from typing import Any


class Kr5simError(Exception):
    """Root of all kr5sim errors; catch this to handle any of them."""


class InputError(Kr5simError, ValueError):
    """An argument has the wrong shape, is not finite, or is out of its allowed range.

    Args:
        message: what is wrong and what to do
        arg: the argument to blame, or None
        value: the value given for it, or None (not repeated)

    Attributes:
        message: what is wrong and what to do, without the argument's name.
        arg: the argument's name in the Python API (`log_path`, `camera`, ...), if one is to blame.
        value: the value given for it, if worth repeating.
    """

    def __init__(self, message: str, arg: str | None = None, value: object = None) -> None:
        message = " ".join(str(message).split())  # one line, whatever the values printed in it
        self.message, self.arg, self.value = message, arg, value
        shown = " ".join(repr(value).split())
        where = "" if arg is None else (f"{arg}: " if value is None else f"{arg}={shown}: ")
        super().__init__(where + message)


class ModelError(Kr5simError):
    """The MJCF model is missing or does not follow the DH conventions kr5sim relies on."""


class UnreachableError(Kr5simError):
    """A pose (or a path sample) has no IK branch inside the joint limits.

    Args:
        reason: why, in words
        index: the path sample's index, or None for a single pose
        pose: the (4, 4) pose [m], if known
        pose_text: the pose in words, for the message

    Attributes:
        reason: why, in words (outside the reachable shell, or which joints leave their limits).
        index: the path sample's index, or None for a single pose.
        pose: the (4, 4) pose [m], if known.
        pose_text: the pose in words, as the message gives it.
    """

    def __init__(self, reason: str, index: int | None = None, pose: Any = None, pose_text: str = "") -> None:
        self.reason, self.index, self.pose, self.pose_text = reason, index, pose, pose_text
        where = "pose" if index is None else f"path sample {index}"
        if pose_text:
            where += f" ({pose_text})"
        super().__init__(f"{where} is unreachable: {reason}")


class PlanningError(Kr5simError):
    """A planner cannot continue at a path sample (for example, a singular Jacobian).

    Args:
        message: what went wrong
        index: the path sample's index

    Attributes:
        index: the path sample's index.
    """

    def __init__(self, message: str, index: int) -> None:
        self.index = index
        super().__init__(f"path sample {index}: {message}")


class CollisionError(PlanningError):
    """A planned sample where the arm collides with the floor, an obstacle or itself (or comes closer
    than the clearance margin): the plan's collision screen, before anything is simulated. A contact
    in the simulation itself is a `ContactError`.

    Args:
        message: what collides with what
        index: the path sample's index
        t: its time on the path [s], or None

    Attributes:
        index: the path sample's index.
        t: its time on the path [s] (None if not known).
    """

    def __init__(self, message: str, index: int, t: float | None = None) -> None:
        self.t = t
        super().__init__(message, index)


class SimulationError(Kr5simError):
    """A simulation stopped early; its subclasses say why (catch this for any of them).

    Args:
        message: why it stopped
        log: the `SimLog` until then, or None
        written: the log files written for it
        t: the simulated time it stopped at [s], or None
        tick: the control tick in force then, or None
        **data: the subclass's own attributes (its `data`), by name

    Attributes:
        status: the sweep's status word for it (`"error"` here; each subclass has its own).
        log: the `SimLog` of what was simulated until then (None if nothing was).
        written: the log files written for it, if any.
        t: the simulated time [s] it stopped at (None if not known).
        tick: the control tick in force then (None if not known, or before the first).
    """

    status = "error"
    data: tuple[str, ...] = ()  # the subclass's own attributes, given as keywords (all None by default)

    def __init__(
        self,
        message: str,
        log: Any = None,
        written: tuple[Any, ...] = (),
        *,
        t: float | None = None,
        tick: int | None = None,
        **data: Any,
    ) -> None:
        unknown = sorted(set(data) - set(self.data))
        if unknown:
            raise TypeError(f"{type(self).__name__} takes no data {unknown[0]!r} (its data: {self.data})")
        self.log, self.written, self.t, self.tick = log, written, t, tick
        for name in self.data:
            setattr(self, name, data.get(name))
        super().__init__(message)


class DivergedError(SimulationError):
    """The simulation diverged: its state is not finite, MuJoCo warned (it resets an unstable state),
    or the end-effector strayed beyond `max_error_mm` from the path.

    Attributes:
        error_mm: the end-effector's distance from the path [mm] then (None for the other two causes).
    """

    status = "diverged"
    data = ("error_mm",)
    error_mm: float | None


class InfeasibleError(SimulationError):
    """A joint ran faster than `speed_tolerance` times the KR5's maximum speed.

    Attributes:
        joint: the fastest joint then, numbered 1-6 (as the message names it).
        ratio: its speed over its maximum speed.
    """

    status = "infeasible"
    data = ("joint", "ratio")
    joint: int | None
    ratio: float | None


class ContactError(SimulationError):
    """The simulated arm touched the floor, an obstacle or itself while contacts were not allowed
    (`allow_collision`). A collision found in the plan, before the simulation, is a `CollisionError`.

    Attributes:
        pair: the two geoms in contact, as "A/B".
        depth_mm: their penetration [mm].
        force_n: the largest normal force then [N].
    """

    status = "collision"
    data = ("pair", "depth_mm", "force_n")
    pair: str | None
    depth_mm: float | None
    force_n: float | None


class ControllerError(SimulationError):
    """The controller in the loop failed: it raised, overran its tick budget, answered something that
    is not six finite numbers, or its host process died (`.tick` None: before tick 0, in `reset()`).

    Attributes:
        controller: the controller's name.
    """

    status = "controller"
    data = ("controller",)
    controller: str | None


class RenderError(Kr5simError):
    """Rendering cannot start or failed: the message says what to install or set."""


class Kr5simWarning(UserWarning):
    """Something worth knowing that does not stop the work (a rate outside the paper's range, a plan
    step faster than the KR5's joints); the command line prints each as one line."""
