"""A plan as text, JSON-ready records, and files (.csv, .json or .npz, written atomically)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from kr5sim.errors import InputError
from kr5sim.files import atomic_path, write_text
from kr5sim.planners import Plan

FORMATS = (".csv", ".json", ".npz")
CSV_COLUMNS = (
    ["k", "t_s", "s_m", "x_m", "y_m", "z_m"]
    + [f"q{i}_rad" for i in range(1, 7)]
    + ["branch", "singular", "branch_change", "within_limits", "speed_ratio", "feasible"]
    + ["pos_err_mm", "ori_err_deg"]
)


def plan_summary(plan: Plan, path_name: str) -> dict[str, Any]:
    """`Plan.summary()` plus the path's name and the start branch."""
    return {"path": path_name, **plan.summary(), "start_branch": plan.labels[0]}


def plan_text(plan: Plan, path_name: str) -> str:
    """A short terminal summary of a plan; infeasible steps and limit violations are listed."""
    s = plan_summary(plan, path_name)
    how = f"{s['planner']}" + (f" ({s['criterion']})" if s["criterion"] else "") + f", task {s['task']}"
    rows = [
        ["path", f"{path_name}: {s['samples']} samples over {s['duration_s']:.3f} s"],
        ["planner", how],
        ["start branch", s["start_branch"]],
        ["position error [mm]", f"max {s['pos_err_max_mm']:.3e}, final {s['pos_err_final_mm']:.3e}"],
        ["orientation error [deg]", f"max {s['ori_err_max_deg']:.3e}, final {s['ori_err_final_deg']:.3e}"],
        ["branch changes", str(s["branch_changes"])],
        ["singular samples", str(s["singular_samples"])],
        ["samples outside joint limits", str(s["limit_violations"])],
        [
            "infeasible steps",
            f"{s['infeasible_steps']} (peak joint speed {s['speed_ratio_max']:.2f} x the KR5's maximum)",
        ],
        ["planning time [ms]", f"{s['time_s'] * 1e3:.3f}"],
    ]
    width = max(len(key) for key, _ in rows)
    lines = [f"{key.ljust(width)}  {value}" for key, value in rows]
    bad = np.flatnonzero(~plan.feasible)
    if bad.size:
        joint = np.argmax(plan.joint_speed[bad] / plan.max_speed, axis=-1) + 1
        listed = ", ".join(f"{k} (A{j})" for k, j in zip(bad[:10], joint[:10], strict=True))
        lines.append(
            f"infeasible steps (sample, fastest joint): {listed}" + (" ..." if bad.size > 10 else "")
        )
    outside = np.flatnonzero(~plan.within_limits)
    if outside.size:
        lines.append(
            f"samples outside the joint limits: {outside[:10].tolist()}"
            + (" ..." if outside.size > 10 else "")
        )
    return "\n".join(lines)


def plan_records(plan: Plan) -> dict[str, list[Any]]:
    """Per-sample columns as lists (SI units, errors in mm and deg)."""
    return {
        "t_s": plan.samples.t.tolist(),
        "s_m": plan.samples.s.tolist(),
        "position_m": plan.samples.pose[:, :3, 3].tolist(),
        "q_rad": plan.q.tolist(),
        "branch": plan.labels,
        "singular": plan.singular.tolist(),
        "branch_change": plan.branch_change.tolist(),
        "within_limits": plan.within_limits.tolist(),
        "joint_speed_rad_s": plan.joint_speed.tolist(),
        "speed_ratio": plan.speed_ratio.tolist(),
        "feasible": plan.feasible.tolist(),
        "pos_err_mm": (plan.pos_error * 1e3).tolist(),
        "ori_err_deg": np.degrees(plan.ori_error).tolist(),
    }


def plan_json(plan: Plan, path_name: str) -> str:
    """{"summary": {...}, "samples": {column: [...]}} as JSON text."""
    return json.dumps(
        {"summary": plan_summary(plan, path_name), "samples": plan_records(plan)}, allow_nan=False
    )


def check_plan_target(target: str | Path) -> Path:
    """The output file, if its suffix names a format and it is not a folder (checked before planning)."""
    target = Path(target)
    suffix = target.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(
            f"--out {target}: unknown format {suffix or '(none)'!r}; use one of {', '.join(FORMATS)}"
        )
    if target.is_dir():
        raise InputError(f"--out {target}: is a folder; give a file name ending in {', '.join(FORMATS)}")
    return target


def write_plan(plan: Plan, target: str | Path, path_name: str) -> Path:
    """Write the plan to `target`; the format follows the suffix (.csv, .json or .npz)."""
    target = check_plan_target(target)
    suffix = target.suffix.lower()
    if suffix == ".json":
        return write_text(target, plan_json(plan, path_name) + "\n")
    if suffix == ".csv":
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        rec = plan_records(plan)
        for k in range(len(plan.q)):
            writer.writerow(
                [
                    k,
                    rec["t_s"][k],
                    rec["s_m"][k],
                    *rec["position_m"][k],
                    *rec["q_rad"][k],
                    rec["branch"][k],
                    int(rec["singular"][k]),
                    int(rec["branch_change"][k]),
                    int(rec["within_limits"][k]),
                    f"{rec['speed_ratio'][k]:.6g}",
                    int(rec["feasible"][k]),
                    rec["pos_err_mm"][k],
                    rec["ori_err_deg"][k],
                ]
            )
        return write_text(target, buf.getvalue())
    with atomic_path(target) as tmp, tmp.open("wb") as fh:
        np.savez(
            fh,
            t=plan.samples.t,
            s=plan.samples.s,
            pose=plan.samples.pose,
            velocity=plan.samples.velocity,
            q=plan.q,
            slot=plan.slot,
            singular=plan.singular,
            branch_change=plan.branch_change,
            within_limits=plan.within_limits,
            joint_speed=plan.joint_speed,
            speed_ratio=plan.speed_ratio,
            feasible=plan.feasible,
            pos_error_m=plan.pos_error,
            ori_error_rad=plan.ori_error,
            summary=json.dumps(plan_summary(plan, path_name)),
        )
    return target
