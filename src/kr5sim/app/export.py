"""A plan as JSON-ready records and as a file (.csv, .json or .npz, written atomically)."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from kr5sim.checks import instance
from kr5sim.errors import InputError
from kr5sim.files import atomic_path, check_folder, write_text
from kr5sim.geometry import pose_to_kuka, theta_to_kuka_axes
from kr5sim.planning import Plan

FORMATS = (".csv", ".json", ".npz")
CSV_COLUMNS = (
    ["k", "t_s", "s_m", "x_m", "y_m", "z_m"]
    + [f"q{i}_rad" for i in range(1, 7)]
    + ["branch", "singular", "branch_change", "within_limits", "speed_ratio", "feasible"]
    + ["pos_err_mm", "ori_err_deg", "sigma_min"]
)
KUKA_COLUMNS = [f"A{i}_deg" for i in range(1, 7)] + ["X_mm", "Y_mm", "Z_mm", "A_deg", "B_deg", "C_deg"]


def plan_records(plan: Plan, kuka: bool = False) -> dict[str, list[Any]]:
    """Per-sample columns as lists (SI units, errors in mm and deg, `sigma_min` the smallest singular
    value of the Jacobian); with `kuka` also the targets as
    KUKA axis values A1..A6 [deg] and the desired TCP pose as X, Y, Z [mm], A, B, C [deg]."""
    extra = {}
    if kuka:
        extra = {
            "kuka_axes_deg": theta_to_kuka_axes(plan.q).tolist(),
            "kuka_desired_pose_mm_deg": pose_to_kuka(plan.samples.pose).tolist(),
        }
    return extra | {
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
        "sigma_min": plan.sigma_min.tolist(),
    }


def plan_kuka_arrays(plan: Plan, kuka: bool) -> dict[str, Any]:
    """The .npz's KUKA arrays (`kuka_axes_deg` (N, 6), `kuka_desired_pose_mm_deg` (N, 6)), or none."""
    if not kuka:
        return {}
    return {
        "kuka_axes_deg": theta_to_kuka_axes(plan.q),
        "kuka_desired_pose_mm_deg": pose_to_kuka(plan.samples.pose),
    }


def plan_json(plan: Plan, kuka: bool = False) -> str:
    """{"summary": {...}, "samples": {column: [...]}} as JSON text (`kuka`: see `plan_records`)."""
    return json.dumps({"summary": plan.summary(), "samples": plan_records(plan, kuka)}, allow_nan=False)


def check_plan_target(target: str | Path) -> Path:
    """The output file, if its suffix names a format and it is not a folder (checked before planning)."""
    if not isinstance(target, str | os.PathLike) or not str(target).strip():
        raise InputError(f"give a file name ending in {', '.join(FORMATS)}", arg="out", value=str(target))
    target = Path(target)
    if target.is_dir():
        raise InputError(
            f"is a folder; give a file name ending in {', '.join(FORMATS)}", arg="out", value=str(target)
        )
    suffix = target.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(
            f"unknown format {suffix or '(none)'!r}; use one of {', '.join(FORMATS)}",
            arg="out",
            value=str(target),
        )
    check_folder(target, "out")
    return target


def write_plan(plan: Plan, target: str | Path, kuka: bool = False) -> Path:
    """Write the plan to `target`; the format follows the suffix (.csv, .json or .npz). `kuka` adds the
    KUKA columns (A1..A6 [deg]; the desired TCP's X, Y, Z [mm], A, B, C [deg]) after the others.

    Args:
        plan: the plan (`kr5sim.plan`)
        target: the file: .csv, .json or .npz
        kuka: add KUKA's columns

    Raises:
        InputError: another suffix, or a file that cannot be written.
    """
    instance(plan, Plan, "plan", "from kr5sim.plan")
    target = check_plan_target(target)
    suffix = target.suffix.lower()
    if suffix == ".json":
        return write_text(target, plan_json(plan, kuka) + "\n")
    if suffix == ".csv":
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(CSV_COLUMNS + (KUKA_COLUMNS if kuka else []))
        rec = plan_records(plan, kuka)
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
                    rec["sigma_min"][k],
                    *((*rec["kuka_axes_deg"][k], *rec["kuka_desired_pose_mm_deg"][k]) if kuka else ()),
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
            sigma_min=plan.sigma_min,
            summary=json.dumps(plan.summary()),
            **plan_kuka_arrays(plan, kuka),
        )
    return target
