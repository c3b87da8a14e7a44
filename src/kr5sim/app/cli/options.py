"""A run's command-line flags, derived from `RunConfig`: `add_config_flags` declares a command's share
of them (each field's flag, help, unit, choices and default) and `config_from_args` turns the parsed
flags back into a `RunConfig`."""

from __future__ import annotations

import argparse
import math
from typing import Any

from kr5sim.experiment import RunConfig, check_value, config_options, option_pair
from kr5sim.kinematics import KR5


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def positive_int(text: str) -> int:
    """argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def add_config_flags(  # noqa: C901  (one branch per argparse form a field can take)
    p: argparse.ArgumentParser, command: str, cls: type[RunConfig] = RunConfig, skip: tuple[str, ...] = ()
) -> None:
    """The flags of `command` (one of `experiment.COMMANDS`) for each field of `cls` that has one, but
    `skip`; mutually exclusive where a field's `group` says so."""
    groups: dict[str, Any] = {}
    for name, (f, meta) in config_options(cls).items():
        if meta.flag is None or command not in meta.commands or name in skip:
            continue
        target: Any = p
        if meta.group is not None:
            if meta.group not in groups:
                groups[meta.group] = p.add_mutually_exclusive_group()
            target = groups[meta.group]
        default = meta.defaults.get(command, f.default)
        if meta.number and isinstance(default, str):  # a word ("task"): no number given, the field's own
            default = None
        kwargs: dict[str, Any] = {"dest": name, "help": meta.help}
        if meta.switch:
            kwargs.update(action="store_true", default=False)
        elif name == "controller_options":
            kwargs.update(type=option_pair, action="append", default=[], metavar=meta.metavar)
        else:
            kwargs.update(default=default, metavar=meta.metavar)
            if meta.choices is not None:
                kwargs.update(choices=meta.choices, metavar=None)
            if meta.nargs is not None:
                kwargs["nargs"] = meta.nargs
            if meta.number:
                kwargs["type"] = positive_int if f.type == "int" else finite_float
        target.add_argument(meta.flag, **kwargs)
        if meta.companion is not None:
            target.add_argument(meta.companion[0], action="store_true", help=meta.companion[1])


def config_from_args(
    args: argparse.Namespace, command: str, cls: type[RunConfig] = RunConfig, **changes: Any
) -> RunConfig:
    """The `RunConfig` that `command`'s parsed flags ask for (fields without a flag there keep their
    defaults), with `changes` on top."""
    values: dict[str, Any] = {}
    for name, (f, meta) in config_options(cls).items():
        if meta.flag is None or command not in meta.commands or not hasattr(args, name):
            continue
        value = getattr(args, name)
        if meta.cli is not None:
            value = meta.cli(args, value)
        elif value is None and meta.defaults.get(command, f.default) is not None:
            continue  # not given, and None is not the default: the field's own default
        values[name] = value
    return cls(**{**values, **changes})


def add_kuka(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--kuka",
        action="store_true",
        help=f"speak KUKA: {what}; joint angles as axis values A1..A6 [deg] (theta = -A1, -A2, 90 - A3,"
        " -A4, -A5, -A6), poses as X, Y, Z [mm], A, B, C [deg] (R = Rz(A) Ry(B) Rx(C)) of the TCP in the"
        " base frame; --json adds kuka_* keys (see docs/guide/cli.md)",
    )


def add_tool(p: argparse.ArgumentParser) -> None:
    """`RunConfig.tool`'s flag alone, for the commands that take a tool but run nothing (info, fk, ik)."""
    _, meta = config_options()["tool"]
    p.add_argument("--tool", dest="tool", default=None, metavar=meta.metavar, help=meta.help)


def robot_of(args: argparse.Namespace) -> KR5:
    """The KR5 with --tool's tool (checked as `RunConfig.tool` is), else b6 = 0."""
    _, meta = config_options()["tool"]
    assert meta.cli is not None
    tool = check_value("tool", meta.cli(args, args.tool))
    return KR5() if tool is None else KR5(tool=tool)
