"""The command line's motion and collision options, shared by `plan` and `run`: `--timing
profile|feasible`, `--override PCT` (a task's PTP moves), `--clearance MM` and `--allow-collision`."""

from __future__ import annotations

import argparse
import math


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def add_motion(p: argparse.ArgumentParser) -> None:
    """--timing and --override, shared by `plan` and `run`."""
    p.add_argument(
        "--timing",
        default="profile",
        choices=("profile", "feasible"),
        help="profile (default): the speed and acceleration asked for; feasible: re-timed time-optimally"
        " so that no joint exceeds its speed and acceleration limits (the geometry kept)",
    )
    p.add_argument(
        "--override",
        type=finite_float,
        metavar="PCT",
        help="the task's PTP moves at this share of the axes' speed [%%] (a pendant's override; the"
        " acceleration scales with its square, the jerk with its cube; default: the task's, else 100)",
    )


def add_collision(p: argparse.ArgumentParser) -> None:
    """--clearance and --allow-collision, shared by `plan` and `run`."""
    p.add_argument(
        "--clearance",
        type=finite_float,
        default=0.0,
        metavar="MM",
        help="the margin the arm must keep from the floor, the task's obstacles and itself [mm] (default 0)",
    )
    p.add_argument(
        "--allow-collision",
        action="store_true",
        help="report a colliding plan (and, for run, the simulated contacts) and go on, instead of exit 2",
    )
