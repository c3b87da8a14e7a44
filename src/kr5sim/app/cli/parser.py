"""The `kr5sim` argument parser: one function per command."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any, NoReturn

from kr5sim.app.cli.compare import add_compare
from kr5sim.app.cli.iso9283 import add_iso9283
from kr5sim.app.cli.krl import add_krl
from kr5sim.app.cli.options import add_kuka, add_tool, finite_float, positive_int
from kr5sim.app.cli.plan_run import add_plan_arguments, add_run_arguments
from kr5sim.app.cli.sweep import add_sweep
from kr5sim.app.cli.view import add_view
from kr5sim.app.compare import CONFIG_KEYS
from kr5sim.viz import KEYS


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _add_six_numbers(
    p: argparse.ArgumentParser, dest: str, metavar: str, what: str, deg_help: str, json_help: str
) -> None:
    """The six positional numbers of `fk` and `ik` with their --deg, --tool and --json flags."""
    p.add_argument(dest, nargs="+", type=finite_float, metavar=metavar, help=what)
    p.add_argument("--deg", action="store_true", help=deg_help)
    add_tool(p)
    p.add_argument("--json", action="store_true", help=json_help)


# each command's one-line help and its --help description
ABOUT = {
    "info": (
        "print the model: DH table, limits, speeds, masses, home pose",
        "Print the KR5 Arc's DH table, joint limits, maximum speeds and link masses "
        "(all read from models/kr5_arc.xml) and the end-effector pose at the home keyframe.",
    ),
    "fk": (
        "forward kinematics: joint angles -> end-effector pose",
        "Print the end-effector pose for six joint angles (paper eq. 1-4): position "
        "[m] and ZYZ Euler angles R = Rz(phi) Ry(theta) Rz(psi).",
    ),
    "ik": (
        "inverse kinematics: a pose -> all eight closed-form branches",
        "List the eight closed-form IK branches (paper section 2.1) of the pose "
        "[X, Y, Z, PHI, THETA, PSI] (metres; ZYZ Euler angles R = Rz(phi) Ry(theta) Rz(psi)): each "
        "branch's joint angles, whether it exists and lies inside the joint limits, the joints that "
        "violate them, its FK residual and manipulability, and any singularity. Exit code 2 when no "
        "branch is usable (the message says why).",
    ),
    "plan": (
        "plan joint targets along a path with one of the planners",
        "Sample a path (the paper's `line` or `circle`, or a TOML task file) in equal "
        "steps or in time at a control rate, plan joint targets with a planner, and print a summary: "
        "the planner's own position and orientation error against the path, branch changes, "
        "singular samples, joint-limit violations and the steps whose joint speeds exceed the KR5's "
        "maximum speeds. Exit code 2 if a sample is unreachable or the planner cannot continue.",
    ),
    "run": (
        "simulate a path in MuJoCo: planner targets at a control rate drive the servos",
        "Plan a path at a control rate and simulate the KR5 in MuJoCo: position servos "
        "follow the planner's joint targets (held or interpolated between ticks), or a controller's "
        "in the loop on the measured state (--controller), on the ideal or a realistic plant (--plant); "
        "print the "
        "end-effector's tracking error against the path, peak joint speeds and torques against the "
        "KR5's limits, and the realtime factor. With no options: the paper's line, analytic first3, "
        "25 Hz, 0.25 m/s with a 1 m/s^2 trapezoidal profile, linear interpolation, servo pd-id. Exit "
        "code 2 when the run diverges or becomes infeasible (the log so far is kept).",
    ),
    "paper": (
        "reproduce the paper's Tables 3 and 4 and Figure 5, with simulation videos",
        "Rerun the paper's experiments: the Jacobian inverse at 100-800 steps (Table 3), the "
        "analytic IK with each selection criterion (Table 4) and its error, on the paper's line and "
        "circle. Prints the tables beside the paper's and writes report.md, report.json, "
        "figure5.png and four MP4s (line and circle, analytic and Jacobian, simulated in MuJoCo) "
        "into --out.",
    ),
    "compare": (
        "run 2-4 configurations of one task and show them together: one video, one plot, one table",
        "Simulate the same task with two to four configurations (planners, controllers, "
        "servos, rates, a payload known or not) and write into --out: compare.mp4 (the arms side by "
        "side, or overlaid with --layout overlay), errors.png (every run's error against time), "
        "compare.md and compare.json (the table) and report.html (all of it on one page). A "
        "configuration is KEY=VALUE pairs joined by commas, on top of the options given here: keys "
        f"{', '.join(CONFIG_KEYS)}. Example: kr5sim compare planner=analytic planner=jacobian,rate=10",
    ),
    "sweep": (
        "evaluate methods over many tasks: a sweep spec's grid on all local cores or a Dask cluster",
        "Expand a sweep spec (TOML: paths, random task generators with a seed, and a grid of"
        " axes) into runs and simulate every one, in worker processes over the usable cores (or on a"
        " Dask cluster), streaming one row per run to --out; `kr5sim sweep report RESULTS` writes the"
        " Markdown report with plots and report.html. Every run runs in a worker process: one that"
        " crashes or hangs costs its row only. Exit code 2 on a bad spec or an --out that exists (give"
        " --resume or --force); 1 when rows were lost to the machine (a full disk: --resume runs them"
        " again) or the results could not be written; 130 when stopped (Ctrl-C, SIGTERM, SIGHUP).",
    ),
    "view": (
        "play a run (or show the arm at a pose) in MuJoCo's interactive viewer; needs a display",
        "Simulate a path as `kr5sim run` does (the same path, planner, rate and plant "
        "options and defaults) and play it in MuJoCo's interactive viewer at real time (--playback "
        "scales it), with the desired path in blue, the end-effector's trail coloured by its error and "
        "the target as a white crosshair; or, with --q, show the arm at a pose. Keys: "
        f"{KEYS}; the mouse moves the camera. Prints the run's summary when the window closes. Needs a "
        "display: without one (or when no window opens) it says so and exits 2; use kr5sim run --video "
        "instead, or xvfb-run.",
    ),
    "iso9283": (
        "the ISO 9283 performance tests in simulation: AP, RP, AD, RD, t, OV, AT, RT, CR, CO",
        "Run ISO 9283's tests on the simulated KR5 Arc: poses P1-P5 in a 400 mm test cube (30 cycles, PTP"
        " at 100, 50 and 10 % override, rated and 10 % load), the line across the measuring plane and a"
        " square corner; print pose accuracy and repeatability, distance accuracy, stabilisation time,"
        " overshoot, path accuracy and repeatability and corner deviation, with the standard's symbols."
        " The plant's randomness is seeded (--seed); --out writes JSON, Markdown and a figure.",
    ),
    "krl": (
        "KUKA KRL programs: run or plan a .src, export a path to .src + .dat",
        "Run KRL programs (a .src with its .dat) on the simulated KR5 Arc, or write a path as a KRL"
        " program. The KRL subset and what is approximated are in docs/guide/krl.md.",
    ),
}


def _command(sub: Any, name: str) -> argparse.ArgumentParser:
    """The parser of command `name`, with its help and description from `ABOUT`."""
    summary, description = ABOUT[name]
    parser: argparse.ArgumentParser = sub.add_parser(name, help=summary, description=description)
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="kr5sim",
        description="MuJoCo testbed for robot manipulation through inverse kinematics on the "
        "KUKA KR5 Arc. Units are SI (metres, radians) unless a flag says otherwise.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, add in ADDERS.items():
        add(_command(sub, name))
    return parser


def _add_info(info: argparse.ArgumentParser) -> None:
    add_tool(info)
    info.add_argument("--json", action="store_true", help="print the facts as JSON (SI units)")


def _add_fk(fk: argparse.ArgumentParser) -> None:
    _add_six_numbers(
        fk,
        "q",
        "Q",
        "six joint angles theta1..6 [rad] (with --kuka: axis values A1..A6 [deg])",
        "read the joint angles in degrees",
        'print {"position": [m], "zyz": [rad], "matrix": 4x4} as JSON',
    )
    add_kuka(fk, "read A1..A6, print the KUKA pose too")


def _add_ik(ik: argparse.ArgumentParser) -> None:
    _add_six_numbers(
        ik,
        "pose",
        "V",
        "X Y Z [m] PHI THETA PSI [rad] (with --kuka: X Y Z [mm] A B C [deg])",
        "read PHI THETA PSI in degrees (output stays SI)",
        'print {"branches": [{"label", "q" [rad], "exists", "within_limits", "violations", '
        '"residual_m", "manipulability"}], "singularity": str|null}',
    )
    add_kuka(ik, "read the pose as X Y Z A B C, list the branches as A1..A6")


def _add_paper(pa: argparse.ArgumentParser) -> None:
    pa.add_argument(
        "--out", default="renders/paper", metavar="DIR", help="output folder (default renders/paper)"
    )
    pa.add_argument(
        "--repeats", type=positive_int, default=5, metavar="N", help="timing runs per job; the median is kept"
    )
    pa.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        metavar="N",
        help="processes rendering the videos side by side (default: one per core, at most 4); the files"
        " are the same for any N",
    )
    pa.add_argument("--json", action="store_true", help="print the report.json object instead of the tables")
    pa.add_argument(
        "--no-videos", action="store_true", help="skip the four simulation videos (tables and figure only)"
    )


# each command's arguments, in the order `kr5sim --help` lists the commands
ADDERS: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "info": _add_info,
    "fk": _add_fk,
    "ik": _add_ik,
    "plan": add_plan_arguments,
    "run": add_run_arguments,
    "paper": _add_paper,
    "sweep": add_sweep,
    "compare": add_compare,
    "view": add_view,
    "iso9283": add_iso9283,
    "krl": add_krl,
}
