"""`SimOptions`: how `simulate` runs a plan, in one checked value (`simulate(plan, options)`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kr5sim.checks import real
from kr5sim.errors import InputError
from kr5sim.sim import monitor
from kr5sim.sim.control import check_interp
from kr5sim.sim.controllers import Controller
from kr5sim.sim.guard import TICK_BUDGET_S
from kr5sim.sim.payload import KNOWN, Payload
from kr5sim.sim.plant_options import PlantOptions

SETTLE_S = 0.5  # [s] simulated after the last tick, holding the final target
"""Simulated after the last tick, holding the final target [s]."""
MAX_SETTLE_S = 1e6  # [s] longer is a typing mistake (11.6 days)
LOG_BUDGET_MB = 16384.0  # [MB] the most a run's kept log may take in its temporary file
"""The most a run's kept log may take in its temporary file [MB]."""

Progress = Callable[[float], None]  # told the fraction done, 0..1


@dataclass(frozen=True)
class SimOptions:
    """How a plan is simulated; checked when made.

    Attributes:
        servo: one of `SERVOS` (None: the plant's, else `DEFAULT_SERVO`).
        interp: `hold` or `linear` (`INTERPOLATIONS`).
        decimation: log every n-th physics step.
        settle: simulated after the path's end [s].
        max_error_mm: the end-effector's error that stops the run (inf: never) [mm].
        speed_tolerance: a joint faster than this times its maximum stops it (None: never) [-].
        log_path: write `<log_path>.csv`, `.npz`, `.json`, streamed (`.failed.*` if the run stops early).
        progress: called with the fraction done.
        log_budget_mb: the most the kept log may take [MB] (past `SPILL_ROWS` rows it goes to an
            unnamed file in `tempfile.gettempdir()`: TMPDIR).
        payload: a load on the flange (`make_payload`).
        believed_payload: the controller model's load (`KNOWN`, None: unknown, or another).
        log_kuka: KUKA's columns in the log files too.
        controller: `precomputed` (None: the plan's targets through MuJoCo's C rollout), a name in
            `CONTROLLERS`, `MODULE:ATTR` or a callable (`kr5sim.sim.controllers`).
        controller_options: the controller's keyword options.
        plant: `ideal` (None), `realistic`, a TOML file or `PlantOptions`.
        tick_budget_s: a user's controller's time per tick [s] (built-in controllers have none).
        allow_collision: record the arm's contacts (floor, the path's obstacles, itself) and go on,
            instead of stopping at the first (`kr5sim.sim.clearance`).
        config: what the run was asked (`RunConfig.summary()`), kept as the summary's `config` block.
    """

    servo: str | None = None
    interp: str = "linear"
    decimation: int = 1
    settle: float = SETTLE_S
    max_error_mm: float = monitor.MAX_ERROR_MM
    speed_tolerance: float | None = monitor.SPEED_TOLERANCE
    log_path: str | Path | None = None
    progress: Progress | None = None
    log_budget_mb: float = LOG_BUDGET_MB
    payload: Payload | None = None
    believed_payload: Payload | str | None = KNOWN
    log_kuka: bool = False
    controller: str | Controller | None = None
    controller_options: Mapping[str, Any] | None = None
    plant: str | Path | PlantOptions | None = None
    tick_budget_s: float = TICK_BUDGET_S
    allow_collision: bool = False
    config: Mapping[str, Any] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.progress is not None and not callable(self.progress):
            raise InputError(
                f"must be a function of the fraction done, or None, got {self.progress!r}", arg="progress"
            )
        check_interp(self.interp)
        d = self.decimation
        if isinstance(d, bool) or not isinstance(d, int) or d < 1:
            raise InputError(f"must be a whole number >= 1, got {d!r}", arg="decimation")
        settle = real(self.settle, "settle")
        if not 0 <= settle <= MAX_SETTLE_S:
            raise InputError(f"settle time must be 0 to {MAX_SETTLE_S:g} s, got {settle:g}", arg="settle")
        if self.max_error_mm != math.inf:  # inf: never stop for the error (run's max_error_mm=None)
            real(self.max_error_mm, "max_error_mm", positive=True)
        if self.speed_tolerance is not None:
            real(self.speed_tolerance, "speed_tolerance", positive=True)
        real(self.log_budget_mb, "log_budget_mb", positive=True)

    def replace(self, **changes: Any) -> SimOptions:
        """A copy with `changes` (checked like new options); an unknown name is an InputError.

        Args:
            **changes: fields and their new values
        """
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise InputError(
                f"simulate takes no option {unknown[0]!r} (its options: {', '.join(sorted(known))})"
            )
        return dataclasses.replace(self, **changes)
