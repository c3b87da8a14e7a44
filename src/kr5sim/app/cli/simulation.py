"""The command line's flags of a planned and simulated path, shared by `plan`, `run`, `view` and
`compare`: --path, --planner, --criterion, --q-start, --max-error, --kuka, the timing (--speed |
--duration, --accel) and `add_simulation`'s set for a run (rate, servo, plant, tool, payload ...)."""

from __future__ import annotations

import argparse

from kr5sim.app.cli.loop import add_loop
from kr5sim.app.cli.motion import add_collision, add_motion, finite_float
from kr5sim.app.cli.tooling import add_payload, add_tool
from kr5sim.kinematics import CRITERIA
from kr5sim.planning import MAX_ERROR_MM, PLANNERS
from kr5sim.sim import DEFAULT_SERVO, INTERPOLATIONS, SERVOS, SETTLE_S


def add_kuka(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--kuka",
        action="store_true",
        help=f"speak KUKA: {what}; joint angles as axis values A1..A6 [deg] (theta = -A1, -A2, 90 - A3,"
        " -A4, -A5, -A6), poses as X, Y, Z [mm], A, B, C [deg] (R = Rz(A) Ry(B) Rx(C)) of the TCP in the"
        " base frame; --json adds kuka_* keys (see the README)",
    )


def add_path_planner(p: argparse.ArgumentParser, criterion: str) -> None:
    """--path, --planner and --criterion, shared by `plan`, `run` and `view`."""
    p.add_argument("--path", default="line", metavar="line|circle|FILE", help="the path (default line)")
    p.add_argument("--planner", default="analytic", choices=PLANNERS, help="default analytic")
    p.add_argument(
        "--criterion",
        default=criterion,
        choices=CRITERIA,
        help=f"branch selection for analytic; the Jacobian planners' start branch (default {criterion})",
    )


def add_max_error(p: argparse.ArgumentParser) -> None:
    """--max-error and --allow-error, shared by `plan`, `run` and `view`."""
    limit = p.add_mutually_exclusive_group()
    limit.add_argument(
        "--max-error",
        type=finite_float,
        default=MAX_ERROR_MM,
        metavar="MM",
        help=f"fail where the plan's own error (and, for run, the simulated error) exceeds this [mm]"
        f" (default {MAX_ERROR_MM:g})",
    )
    limit.add_argument(
        "--allow-error", action="store_true", help="keep a plan however far its own error is off the path"
    )


def add_q_start(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--q-start",
        nargs=6,
        type=finite_float,
        metavar="DEG",
        help="the configuration the arm starts from, theta1..6 [deg] (A1..A6 with --kuka): the first sample's"
        " branch is the one nearest it (default: nearest home; eq. 9 for --criterion manipulability)",
    )


def add_speed(p: argparse.ArgumentParser) -> None:
    """--speed or --duration, and --accel: the path's timing for `run`, `view` and `compare`."""
    timing = p.add_mutually_exclusive_group()
    timing.add_argument(
        "--speed", type=finite_float, metavar="M_S", help="Cartesian speed (default: the task's)"
    )
    timing.add_argument("--duration", type=finite_float, metavar="S", help="travel time instead of --speed")
    p.add_argument(
        "--accel",
        type=finite_float,
        metavar="M_S2",
        help="trapezoidal profile [m/s^2]; 0: the paper's constant speed (default: 1 for line and circle, "
        "else the task's)",
    )


def add_settle(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--settle", type=finite_float, default=SETTLE_S, metavar="S", help="simulated after the end (0.5)"
    )


def add_simulation(p: argparse.ArgumentParser) -> None:
    """A simulated run's flags, shared by `run` and `view`: rate, timing, interpolation, servo, the
    controller and plant, motion and collisions, tool and payload, start, error limit, settling and
    the speed check."""
    p.add_argument("--rate", type=finite_float, default=25.0, metavar="HZ", help="control rate (default 25)")
    add_speed(p)
    p.add_argument(
        "--interp", default="linear", choices=INTERPOLATIONS, help="between ticks (default linear)"
    )
    p.add_argument(
        "--servo", default=None, choices=SERVOS, help=f"default: the --plant's, else {DEFAULT_SERVO}"
    )
    add_loop(p)
    add_motion(p)
    add_collision(p)
    add_tool(p)
    add_payload(p)
    add_q_start(p)
    add_max_error(p)
    add_settle(p)
    p.add_argument(
        "--no-speed-check",
        action="store_true",
        help="do not stop when a joint exceeds 1.1x its maximum speed",
    )
