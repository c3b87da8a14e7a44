"""A kr5sim path as a KRL program a KR C4 loads: NAME.src (BAS(#INITMOV,0), $TOOL, $BASE, $LOAD, a PTP
with E6AXIS to the start, LIN/CIRC to E6POS with S and T, PTP to E6AXIS, $VEL.CP, $ACC.CP, WAIT
SEC for a hold) and NAME.dat (the points). `load` of the files gives back the same path."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kr5sim.errors import InputError
from kr5sim.files import StagedSet
from kr5sim.geometry import pose_to_kuka, theta_to_kuka_axes
from kr5sim.kinematics import KR5, Tool, get_tool, status_turn
from kr5sim.planning import CartesianPath, Circle, Line, load_path

Array = NDArray[np.float64]

DIGITS = 9  # decimals written: 1e-9 mm and 1e-9 deg, far below the 1e-6 mm a round trip keeps
FOLLOW_SAMPLES = 200  # samples along a line or circle when carrying the configuration to its end


def _num(x: float) -> str:
    text = f"{float(x):.{DIGITS}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _axes(q: Array) -> str:
    a = theta_to_kuka_axes(q)
    return "{" + ",".join(f"A{i + 1} {_num(v)}" for i, v in enumerate(a)) + ",E1 0,E2 0,E3 0,E4 0,E5 0,E6 0}"


def _pos(pose: Array, st: tuple[int, int] | None, extra: bool = True) -> str:
    v = pose_to_kuka(pose)
    text = ",".join(f"{k} {_num(x)}" for k, x in zip("XYZABC", v, strict=True))
    if st is not None:
        text += f",S {st[0]},T {st[1]}"
    return "{" + text + (",E1 0,E2 0,E3 0,E4 0,E5 0,E6 0}" if extra else "}")


def _status(robot: KR5, q: Array) -> tuple[int, int]:
    """KUKA's S and T of configuration q [rad] (`kinematics.status_turn`)."""
    s, t = status_turn(robot, q)
    return int(s), int(t)


def export_text(  # noqa: C901  (one branch per kind of segment and setting written)
    path: CartesianPath, name: str, tool: Tool | None = None, source: str = ""
) -> tuple[str, str]:
    """The .src and .dat texts of `path` as program `name`, with `tool` (default: the path's own, else
    b6 = 0) as $TOOL.

    Args:
        path: the path
        name: the program's name (a letter, then letters, digits or _, at most 24)
        tool: the tool written as $TOOL; None: the path's, else b6 = 0
        source: where the path came from, named in the header comment

    Raises:
        InputError: a name KRL does not take.
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,23}", name):
        raise InputError(
            "a KRL program name is a letter then letters, digits or _, at most 24", arg="name", value=name
        )
    tool = tool if tool is not None else get_tool(path.tool) if path.tool is not None else get_tool(None)
    robot = KR5(tool=tool)
    first = path.segments[0]
    q = robot.follow(first.start[None], None, "all").q[0]
    src = [
        "&ACCESS RVP",
        "&REL 1",
        "&PARAM TEMPLATE = C:\\KRC\\Roboter\\Template\\vorgabe",
        "&PARAM EDITMASK = *",
        f"DEF {name}( )",
        f"; written by kr5sim krl export{' from ' + source if source else ''}: {path.name}",
        ";FOLD INI",
        "  BAS (#INITMOV,0 )",
        ";ENDFOLD (INI)",
        f"$TOOL = {_pos(tool.flange, None, extra=False)}",
        "$BASE = {X 0,Y 0,Z 0,A 0,B 0,C 0}",
    ]
    load = path.payload
    if load is not None:
        com = load.get("com_mm", [0.0, 0.0, 0.0])
        j = load.get("inertia_kg_m2", [0.0, 0.0, 0.0])
        cm = f"{{X {_num(com[0])},Y {_num(com[1])},Z {_num(com[2])},A 0,B 0,C 0}}"
        inertia = f"{{X {_num(j[0])},Y {_num(j[1])},Z {_num(j[2])}}}"
        src.append(f"$LOAD = {{M {_num(load['mass_kg'])},CM {cm},J {inertia}}}")
    if path.accels is None:
        src.append("; the path runs at constant speed; a KR C ramps every move with $ACC.CP")
    dat = ["&ACCESS RVP", "&REL 1", f"DEFDAT {name}", "DECL E6AXIS XSTART=" + _axes(q)]
    src.append("PTP XSTART")
    speed = accel = override = None
    n = 0
    for k, seg in enumerate(path.segments):
        if getattr(seg, "timed", False):
            traj = seg.trajectory  # type: ignore[union-attr]
            if np.array_equal(traj.q_start, traj.q_goal):
                src.append(f"WAIT SEC {_num(traj.duration)}")
                continue
            percent = _num(traj.override * 100.0)
            if percent != override:
                src.append(f"BAS (#VEL_PTP,{percent})")
                override = percent
            n += 1
            dat.append(f"DECL E6AXIS XP{n}=" + _axes(traj.q_goal))
            src.append(f"PTP XP{n}")
            q = np.array(traj.q_goal)
            continue
        if speed != path.speeds[k]:
            speed = path.speeds[k]
            src.append(f"$VEL.CP = {_num(speed)}")
        if path.accels is not None and accel != path.accels[k]:
            accel = path.accels[k]
            src.append(f"$ACC.CP = {_num(accel)}")
        poses = seg.evaluate(np.linspace(0.0, seg.length, FOLLOW_SAMPLES))[0]
        q = robot.follow(poses, q, "all").q[-1]
        if isinstance(seg, Line):
            n += 1
            dat.append(f"DECL E6POS XP{n}=" + _pos(seg.end, _status(robot, q)))
            src.append(f"LIN XP{n}")
        elif isinstance(seg, Circle):
            sweep = float(seg.sweep)
            step = np.sign(sweep) * min(abs(sweep), 2 * np.pi) / 3.0
            at = seg.evaluate(np.array([abs(step), 2 * abs(step)]) * seg.radius)[0]
            aux, target = at[0], at[1].copy()
            target[:3, :3] = seg.end[:3, :3]
            dat.append(f"DECL E6POS XP{n + 1}=" + _pos(aux, None))
            dat.append(f"DECL E6POS XP{n + 2}=" + _pos(target, _status(robot, q)))
            src.append(f"CIRC XP{n + 1}, XP{n + 2}, CA {_num(np.degrees(abs(sweep)))}")
            n += 2
        else:
            raise InputError(
                f"segment {k} is a {type(seg).__name__}: KRL export writes lines, circles and PTP moves"
            )
    src.append("END")
    dat.append("ENDDAT")
    return "\r\n".join(src) + "\r\n", "\r\n".join(dat) + "\r\n"


def export(
    spec: str | os.PathLike[str] | CartesianPath,
    out: str | os.PathLike[str],
    name: str | None = None,
    tool: Any = None,
) -> tuple[Path, Path]:
    """Write `spec` (a task file, `line`, `circle` or a CartesianPath) as NAME.src and NAME.dat into
    the folder `out` (made if missing); NAME defaults to the task's name. Returns the two paths.

    Args:
        spec: a task file, "line", "circle" or a `CartesianPath`
        out: the folder to write into
        name: the program's name (a letter, then letters, digits or _, at most 24); None: the task's
        tool: the tool written as $TOOL (as `get_tool` takes it); None: the task's, else b6 = 0
    """
    path = spec if isinstance(spec, CartesianPath) else load_path(str(spec))
    stem = name or re.sub(r"[^A-Za-z0-9_]", "_", path.name)[:24] or "kr5sim"
    if not re.match(r"[A-Za-z_]", stem):
        stem = f"P_{stem}"[:24]
    src, dat = export_text(
        path,
        stem,
        None if tool is None else get_tool(tool),
        str(spec) if not isinstance(spec, CartesianPath) else "",
    )
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    src_path, dat_path = folder / f"{stem}.src", folder / f"{stem}.dat"
    with StagedSet([src_path, dat_path]) as staged:  # both whole, or neither
        for temp, text in zip(staged.temps, (src, dat), strict=True):
            temp.write_text(text, encoding="utf-8", newline="")
        staged.commit()
    return src_path, dat_path
