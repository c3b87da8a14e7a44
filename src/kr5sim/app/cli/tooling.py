"""The command line's tool and payload options: `--tool B6|NAME|FILE`, `--payload KG` and friends."""

from __future__ import annotations

import argparse
import math
from typing import Any

from kr5sim.errors import InputError
from kr5sim.kinematics import tool_names
from kr5sim.planning import CartesianPath
from kr5sim.sim import KNOWN, make_payload


def tool_spec(text: str) -> float | str:
    """--tool's value: a number is the b6 shorthand [m]; anything else a tool's name or TOML file."""
    try:
        value = float(text)
    except ValueError:
        return text
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def add_tool(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tool",
        type=tool_spec,
        default=None,
        metavar="B6|NAME|FILE",
        help="the tool: a number is b6, the TCP's offset beyond the wrist centre along axis 6 [m] (0.115"
        f" is the flange point); a name from models/tools.toml ({', '.join(tool_names())}); or a TOML"
        " file with a [tool] table. Default: a task file's `tool`, else b6 = 0, the paper's point C",
    )


def add_payload(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--payload", type=float, default=None, metavar="KG", help="a load on the flange [kg], at most 5"
    )
    p.add_argument(
        "--payload-com",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="its centre of mass in KUKA's flange frame [mm] (default 0 0 0)",
    )
    p.add_argument(
        "--payload-inertia",
        type=float,
        nargs=3,
        default=None,
        metavar=("JX", "JY", "JZ"),
        help="its principal moments about the centre of mass, flange axes [kg m^2] (default: a 50 mm sphere)",
    )
    p.add_argument(
        "--believed-payload",
        default=KNOWN,
        metavar="known|none|KG",
        help="what the controller's model carries: the payload (known, the default), none, or KG at the"
        " same centre of mass",
    )


def tool_kwargs(args: argparse.Namespace, path: CartesianPath | None = None) -> dict[str, Any]:
    """`KR5`'s tool arguments from --tool (default: the task file's tool, else b6 = 0)."""
    if isinstance(args.tool, float):
        return {"tool_offset": args.tool}
    if args.tool is not None:
        return {"tool": args.tool}
    return {"tool": path.tool} if path is not None and path.tool is not None else {}


def payload_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """`run`'s payload and believed_payload from --payload, --payload-com, --payload-inertia and
    --believed-payload (no --payload: the task file's, if it has one; a believed mass sits at the
    real load's centre of mass)."""
    out: dict[str, Any] = {}
    if args.payload is not None:
        out["payload"] = make_payload(
            args.payload, args.payload_com, args.payload_inertia, name=f"{args.payload:g} kg"
        )
    elif tuple(args.payload_com) != (0.0, 0.0, 0.0) or args.payload_inertia is not None:
        raise InputError("--payload-com and --payload-inertia describe a --payload: give its mass too")
    if args.believed_payload == KNOWN:
        return out
    if args.believed_payload == "none":
        return {**out, "believed_payload": None}
    try:
        mass = float(args.believed_payload)
    except ValueError:
        raise InputError(
            "must be 'known', 'none' or a mass [kg]", arg="believed_payload", value=args.believed_payload
        ) from None
    return {**out, "believed_payload": mass}  # placed by `run` at the real load's centre of mass
