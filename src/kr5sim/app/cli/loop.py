"""The command line's closed-loop options: `--controller NAME|MODULE:ATTR`, `--controller-option
KEY=VALUE` (repeatable), `--plant ideal|realistic|FILE` and `--tick-budget S`."""

from __future__ import annotations

import argparse
import ast
from typing import Any

from kr5sim.errors import InputError
from kr5sim.sim import CONTROLLERS, PRESETS, TICK_BUDGET_S


def option_pair(text: str) -> tuple[str, Any]:
    """KEY=VALUE, the value a Python literal (number, True/False, quoted string, list) or else text."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE with KEY a Python name, got {text!r}")
    try:
        parsed = ast.literal_eval(value.strip())
    except (ValueError, SyntaxError):
        parsed = value.strip()
    return key.strip(), parsed


def add_loop(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller",
        default="precomputed",
        metavar="NAME|MODULE:ATTR",
        help=f"who sets the joint targets at each tick: {', '.join(CONTROLLERS)} (default precomputed: the"
        " --planner's targets, open loop), or MODULE:ATTR (a class or function; MODULE importable from the"
        " working directory, or path/to/file.py)",
    )
    p.add_argument(
        "--controller-option",
        type=option_pair,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a keyword option for the controller (repeatable), e.g. gain=0.5",
    )
    p.add_argument(
        "--plant",
        default="ideal",
        metavar="|".join(PRESETS) + "|FILE",
        help="how the simulated arm differs from the controller's model: ideal (default), realistic"
        " (friction, encoder, delays, mass error, cascade servo; see the README) or a TOML file",
    )
    p.add_argument(
        "--tick-budget",
        type=float,
        default=TICK_BUDGET_S,
        metavar="S",
        help=f"wall time a controller may take for one tick (default {TICK_BUDGET_S:g} s)",
    )


def loop_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """`run`'s controller, controller_options, plant and tick_budget_s from the flags."""
    keys = [key for key, _ in args.controller_option]
    repeated = sorted({key for key in keys if keys.count(key) > 1})
    if repeated:
        raise InputError(f"option {repeated[0]!r} is given twice: give each once", arg="controller_options")
    return {
        "controller": args.controller,
        "controller_options": dict(args.controller_option),
        "plant": args.plant,
        "tick_budget_s": args.tick_budget,
    }
