"""The `kr5sim` command line: a thin layer over the Python API."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from kr5sim import paper, render, sim
from kr5sim.errors import InputError, Kr5simError, UnreachableError
from kr5sim.export import check_plan_target, plan_json, plan_text, write_plan
from kr5sim.ik import BRANCH_LABELS, IKResult
from kr5sim.paths import sample
from kr5sim.planners import PLANNERS, plan
from kr5sim.robot import KR5
from kr5sim.rotations import matrix_to_zyz, pose_from_vector
from kr5sim.selection import CRITERIA
from kr5sim.sim import DEFAULT_SERVO, INTERPOLATIONS, SERVOS, SETTLE_S
from kr5sim.summary import format_table, model_summary, pose_text
from kr5sim.tasks import load_path


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def _add_tool(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tool",
        type=finite_float,
        default=0.0,
        metavar="B6",
        help="tool offset b6 beyond the wrist centre along axis 6 [m] (default 0, the paper's "
        "point C; 0.115 is the KR5 flange)",
    )


def _add_path_planner(p: argparse.ArgumentParser, criterion: str) -> None:
    """--path, --planner and --criterion, shared by `plan` and `run`."""
    p.add_argument("--path", default="line", metavar="line|circle|FILE", help="the path (default line)")
    p.add_argument("--planner", default="analytic", choices=PLANNERS, help="default analytic")
    p.add_argument(
        "--criterion",
        default=criterion,
        choices=CRITERIA,
        help=f"branch selection for analytic; the Jacobian planners' start branch (default {criterion})",
    )


def _add_q_start(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--q-start",
        nargs=6,
        type=finite_float,
        metavar="DEG",
        help="the configuration the arm starts from, six joint angles [deg]: the first sample's branch is "
        "the one nearest it (default: nearest the home pose; eq. 9 for --criterion manipulability)",
    )


def _q_start(args: argparse.Namespace) -> np.ndarray | None:
    return None if args.q_start is None else np.radians(args.q_start)


def _add_six_numbers(
    p: argparse.ArgumentParser, dest: str, metavar: str, what: str, deg_help: str, json_help: str
) -> None:
    """The six positional numbers of `fk` and `ik` with their --deg, --tool and --json flags."""
    p.add_argument(dest, nargs="+", type=finite_float, metavar=metavar, help=what)
    p.add_argument("--deg", action="store_true", help=deg_help)
    _add_tool(p)
    p.add_argument("--json", action="store_true", help=json_help)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="kr5sim",
        description="MuJoCo testbed for robot manipulation through inverse kinematics on the "
        "KUKA KR5 Arc. Units are SI (metres, radians) unless a flag says otherwise.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    info = sub.add_parser(
        "info",
        help="print the model: DH table, limits, speeds, masses, home pose",
        description="Print the KR5 Arc's DH table, joint limits, maximum speeds and link masses "
        "(all read from models/kr5_arc.xml) and the end-effector pose at the home keyframe.",
    )
    _add_tool(info)
    info.add_argument("--json", action="store_true", help="print the facts as JSON (SI units)")

    fk = sub.add_parser(
        "fk",
        help="forward kinematics: joint angles -> end-effector pose",
        description="Print the end-effector pose for six joint angles (paper eq. 1-4): position "
        "[m] and ZYZ Euler angles R = Rz(phi) Ry(theta) Rz(psi).",
    )
    _add_six_numbers(
        fk,
        "q",
        "Q",
        "six joint angles theta1..6 [rad]",
        "read the joint angles in degrees",
        'print {"position": [m], "zyz": [rad], "matrix": 4x4} as JSON',
    )

    ik = sub.add_parser(
        "ik",
        help="inverse kinematics: a pose -> all eight closed-form branches",
        description="List the eight closed-form IK branches (paper section 2.1) of the pose "
        "[X, Y, Z, PHI, THETA, PSI] (metres; ZYZ Euler angles R = Rz(phi) Ry(theta) Rz(psi)): each "
        "branch's joint angles, whether it exists and lies inside the joint limits, the joints that "
        "violate them, its FK residual and manipulability, and any singularity. Exit code 2 when no "
        "branch is usable (the message says why).",
    )
    _add_six_numbers(
        ik,
        "pose",
        "V",
        "X Y Z [m] PHI THETA PSI [rad]",
        "read PHI THETA PSI in degrees (output stays SI)",
        'print {"branches": [{"label", "q" [rad], "exists", "within_limits", "violations", '
        '"residual_m", "manipulability"}], "singularity": str|null}',
    )

    pl = sub.add_parser(
        "plan",
        help="plan joint targets along a path with one of the planners",
        description="Sample a path (the paper's `line` or `circle`, or a TOML task file) in equal "
        "steps or in time at a control rate, plan joint targets with a planner, and print a summary: "
        "the planner's own position and orientation error against the path, branch changes, "
        "singular samples, joint-limit violations and the steps whose joint speeds exceed the KR5's "
        "maximum speeds. Exit code 2 if a sample is unreachable or the planner cannot continue.",
    )
    _add_path_planner(pl, criterion="all")
    when = pl.add_mutually_exclusive_group()
    when.add_argument("--steps", type=positive_int, metavar="N", help="N equal steps (default 100)")
    when.add_argument("--rate", type=finite_float, metavar="HZ", help="samples per second instead of steps")
    pl.add_argument(
        "--speed", type=finite_float, metavar="M_S", help="Cartesian speed [m/s] (default: the task's, 0.25)"
    )
    pl.add_argument(
        "--accel",
        type=finite_float,
        metavar="M_S2",
        help="trapezoidal profile with this acceleration [m/s^2] (default: the task's, else constant speed)",
    )
    _add_tool(pl)
    _add_q_start(pl)
    pl.add_argument("--json", action="store_true", help='print {"summary": {...}, "samples": {...}} as JSON')
    pl.add_argument("--out", metavar="FILE", help="write the plan per sample to FILE (.csv, .json or .npz)")

    ru = sub.add_parser(
        "run",
        help="simulate a path in MuJoCo: planner targets at a control rate drive the servos",
        description="Plan a path at a control rate and simulate the KR5 in MuJoCo: position servos "
        "follow the planner's joint targets (held or interpolated between ticks); print the "
        "end-effector's tracking error against the path, peak joint speeds and torques against the "
        "KR5's limits, and the realtime factor. With no options: the paper's line, analytic first3, "
        "25 Hz, 0.25 m/s with a 1 m/s^2 trapezoidal profile, linear interpolation, servo pd-id. Exit "
        "code 2 when the run diverges or becomes infeasible (the log so far is kept).",
    )
    _add_path_planner(ru, criterion="first3")
    ru.add_argument("--rate", type=finite_float, default=25.0, metavar="HZ", help="control rate (default 25)")
    timing = ru.add_mutually_exclusive_group()
    timing.add_argument(
        "--speed", type=finite_float, metavar="M_S", help="Cartesian speed (default: the task's)"
    )
    timing.add_argument("--duration", type=finite_float, metavar="S", help="travel time instead of --speed")
    ru.add_argument(
        "--accel",
        type=finite_float,
        metavar="M_S2",
        help="trapezoidal profile [m/s^2]; 0: the paper's constant speed (default: 1 for line and circle, "
        "else the task's)",
    )
    ru.add_argument(
        "--interp", default="linear", choices=INTERPOLATIONS, help="between ticks (default linear)"
    )
    ru.add_argument("--servo", default=DEFAULT_SERVO, choices=SERVOS, help=f"default {DEFAULT_SERVO}")
    _add_tool(ru)
    _add_q_start(ru)
    ru.add_argument("--log", metavar="PATH", help="write PATH.csv, PATH.npz and PATH.json (summary)")
    ru.add_argument("--decimation", type=positive_int, default=1, metavar="N", help="log every N-th step")
    ru.add_argument(
        "--settle", type=finite_float, default=SETTLE_S, metavar="S", help="simulated after the end (0.5)"
    )
    ru.add_argument(
        "--no-speed-check",
        action="store_true",
        help="do not stop when a joint exceeds 1.1x its maximum speed",
    )
    ru.add_argument("--json", action="store_true", help='print {"summary": {...}} as JSON')
    ru.add_argument("--video", metavar="PATH", help="render the run to an MP4 (H.264) at PATH")
    ru.add_argument("--still", metavar="PATH", help="render the run's last frame (the whole trail) to a PNG")
    ru.add_argument(
        "--fps", type=finite_float, default=30.0, metavar="N", help="video frame rate (default 30)"
    )
    ru.add_argument("--size", default="640x360", metavar="WxH", help="frame size, even (default 640x360)")
    ru.add_argument(
        "--camera",
        default="overview",
        metavar="NAME|AZ,EL,DIST,X,Y,Z",
        help="the scene's camera (default overview), or a free camera: azimuth, elevation [deg], "
        "distance [m] and the point it looks at [m]; write --camera=-135,-40,... when it starts with -",
    )

    pa = sub.add_parser(
        "paper",
        help="reproduce the paper's Tables 3 and 4 and Figure 5, with simulation videos",
        description="Rerun the paper's experiments: the Jacobian inverse at 100-800 steps (Table 3), the "
        "analytic IK with each selection criterion (Table 4) and its error, on the paper's line and "
        "circle. Prints the tables beside the paper's and writes report.md, report.json, "
        "figure5.png and four MP4s (line and circle, analytic and Jacobian, simulated in MuJoCo) "
        "into --out.",
    )
    pa.add_argument(
        "--out", default="renders/paper", metavar="DIR", help="output folder (default renders/paper)"
    )
    pa.add_argument(
        "--repeats", type=positive_int, default=5, metavar="N", help="timing runs per job; the median is kept"
    )
    pa.add_argument("--json", action="store_true", help="print the report.json object instead of the tables")
    pa.add_argument(
        "--no-videos", action="store_true", help="skip the four simulation videos (tables and figure only)"
    )
    return parser


def positive_int(text: str) -> int:
    """argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _cmd_info(args: argparse.Namespace) -> str:
    robot = KR5(tool_offset=args.tool)
    if not args.json:
        return model_summary(robot)
    facts = {
        "dh": {"a": robot.a.tolist(), "b": robot.b.tolist(), "alpha": robot.alpha.tolist()},
        "joint_limits": robot.joint_limits.tolist(),
        "max_speed": robot.max_speed.tolist(),
        "link_masses": robot.link_masses.tolist(),
        "base_mass": robot.base_mass,
        "home": robot.home.tolist(),
        "home_pose": robot.fk(robot.home).tolist(),
    }
    return json.dumps(facts)


def _cmd_fk(args: argparse.Namespace) -> str:
    if len(args.q) != 6:
        raise InputError(f"expected 6 joint angles Q1..Q6, got {len(args.q)}")
    q = np.deg2rad(args.q) if args.deg else np.asarray(args.q, dtype=np.float64)
    robot = KR5(tool_offset=args.tool)
    pose = robot.fk(q)
    if args.json:
        return json.dumps(
            {
                "position": pose[:3, 3].tolist(),
                "zyz": matrix_to_zyz(pose[:3, :3]).tolist(),
                "matrix": pose.tolist(),
            }
        )
    warn = "" if robot.within_limits(q) else "\nnote: q is outside the joint limits"
    return pose_text(pose) + warn


def _singularity(res: IKResult) -> str | None:
    kinds = [
        name
        for name, flags in (
            ("wrist", res.wrist_singular),
            ("shoulder", res.shoulder_singular),
            ("elbow", res.elbow_singular),
        )
        if flags.any()
    ]
    return "+".join(kinds) or None


def _number(x: float) -> float | None:
    """A float for JSON, None (null) for NaN: a branch that does not exist has no numbers."""
    return None if np.isnan(x) else float(x)


def _cmd_ik(args: argparse.Namespace) -> str:
    if len(args.pose) != 6:
        raise InputError(f"expected a pose X Y Z PHI THETA PSI (6 numbers), got {len(args.pose)}")
    vec = np.asarray(args.pose, dtype=np.float64)
    if args.deg:
        vec[3:] = np.deg2rad(vec[3:])
    robot = KR5(tool_offset=args.tool)
    res = robot.ik(pose_from_vector(vec))
    manip = robot.manipulability(np.where(res.exists[:, None], res.q, 0.0))
    branches: list[dict[str, Any]] = [
        {
            "label": BRANCH_LABELS[k],
            "q": [_number(v) for v in res.q[k]],
            "exists": bool(res.exists[k]),
            "within_limits": bool(res.within_limits[k]),
            "violations": [int(j) + 1 for j in np.flatnonzero(res.violations[k])],
            "residual_m": _number(res.residual_m[k]),
            "manipulability": _number(manip[k]) if res.exists[k] else None,
        }
        for k in range(8)
    ]
    singularity = _singularity(res)
    if args.json:
        text = json.dumps({"branches": branches, "singularity": singularity}, allow_nan=False)
    else:
        rows = [
            [
                b["label"],
                "yes" if b["within_limits"] else ("no" if b["exists"] else "-"),
                " ".join(f"{v:8.3f}" for v in np.rad2deg(b["q"])) if b["exists"] else "does not exist",
                ",".join(map(str, b["violations"])) or "-",
                f"{b['residual_m']:.1e}" if b["exists"] else "-",
                f"{b['manipulability']:.4f}" if b["exists"] else "-",
            ]
            for b in branches
        ]
        header = ["branch", "valid", "theta1..6 [deg]", "violates", "residual [m]", "manipulability"]
        text = format_table(header, rows) + f"\nsingularity: {singularity or 'none'}"
    if not res.within_limits.any():
        print(text)
        raise UnreachableError(str(res.reason.item()))
    return text


def _cmd_plan(args: argparse.Namespace) -> str:
    if args.out:
        check_plan_target(args.out)
    path = load_path(args.path, args.speed, args.accel)
    steps = args.steps if args.steps is not None or args.rate is not None else 100
    samples = sample(path, steps=steps, rate=args.rate)
    result = plan(KR5(args.tool), samples, args.planner, args.criterion, _q_start(args))
    if args.out:
        written = write_plan(result, args.out, path.name)
        if not args.json:
            return plan_text(result, path.name) + f"\nwrote {written}"
    return plan_json(result, path.name) if args.json else plan_text(result, path.name)


def _cmd_run(args: argparse.Namespace) -> str:
    size, camera = render.parse_size(args.size), render.Camera.parse(args.camera)
    if args.video or args.still:
        if args.decimation > 1:
            raise InputError("--video and --still draw every physics step: drop --decimation")
        render.check_request(size, args.video, args.still, camera, args.fps)
    base = None if args.log is None else sim.check_log_target(args.log)
    try:
        log = sim.run(
            args.path,
            args.planner,
            args.criterion,
            args.rate,
            speed=args.speed,
            duration=args.duration,
            accel=args.accel,
            interp=args.interp,
            servo=args.servo,
            tool_offset=args.tool,
            q_start=_q_start(args),
            decimation=args.decimation,
            settle=args.settle,
            speed_tolerance=None if args.no_speed_check else sim.SPEED_TOLERANCE,
            log_path=args.log,
            progress=True,
        )
    except sim.SimulationError as exc:
        if base is not None:
            raise sim.SimulationError(f"{exc} (log so far: {base}.csv, .npz, .json)", exc.log) from None
        raise
    wrote = [f"{base}.csv, {base}.npz, {base}.json"] if base is not None else []
    if log.summary["infeasible_steps"] and not args.json:
        print(
            f"kr5sim run: warning: {log.summary['infeasible_steps']} planned steps need more than the KR5's"
            " joint speeds (see kr5sim plan); the simulated joints stayed within "
            f"{sim.SPEED_TOLERANCE:g}x of them",
            file=sys.stderr,
        )
    if args.video:
        wrote.append(str(render.write_video(log, args.video, args.fps, size, camera, progress=True)))
    if args.still:
        wrote.append(str(render.write_still(log, args.still, size, camera, args.fps)))
    if args.json:
        return json.dumps({"summary": log.summary}, allow_nan=False)
    return sim.summary_text(log.summary) + "".join(f"\nwrote {w}" for w in wrote)


def _cmd_paper(args: argparse.Namespace) -> str:
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out {args.out}: exists and is not a folder")
    result = paper.run(repeats=args.repeats)
    written = paper.write_report(result, args.out)  # the tables and figure first: they stand alone
    if not args.no_videos:
        try:
            videos = paper.render_videos(args.out, progress=True)
        except render.RenderError as exc:
            raise render.RenderError(
                f"{exc}; the report and figure are written (without videos) in {args.out}, "
                "or run kr5sim paper --no-videos"
            ) from None
        written = paper.write_report(result, args.out, videos)
    files = ", ".join(str(p) for p in written)
    if args.json:
        print(f"kr5sim paper: wrote {files}", file=sys.stderr)
        return json.dumps(result.report, indent=2, allow_nan=False)
    return paper.tables_text(result.report) + f"\n\nwrote {files}"


COMMANDS = {
    "info": _cmd_info,
    "fk": _cmd_fk,
    "ik": _cmd_ik,
    "plan": _cmd_plan,
    "run": _cmd_run,
    "paper": _cmd_paper,
}


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `kr5sim` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 2
    previous = signal.signal(signal.SIGTERM, _terminate)  # leave through finally blocks: no temp files
    try:
        print(COMMANDS[args.command](args))
    except KeyboardInterrupt:
        print(f"kr5sim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `kr5sim ... | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Kr5simError as exc:
        print(f"kr5sim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or folder that cannot be written
        where = f" {exc.filename}" if exc.filename else ""
        print(f"kr5sim {args.command}: error: cannot write{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == "__main__":
    sys.exit(main())
