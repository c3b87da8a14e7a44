"""`kr5sim paper`: the paper's experiments (section 3) rerun, side by side with its Tables 3 and 4.

- Table 3: the open-loop Jacobian inverse (eq. 14) on the line and the circle at 100-800 steps:
  the position error at the end of the path and its maximum along the path, and the planning time.
- Table 4: the analytic IK with each of the four selection criteria, 100 steps: planning time.
- The analytic method's position error (the paper: "of the order of 1e-13 mm").
- Figure 5: position error versus step for both methods and both paths.

Times are the median over `repeats` runs of the planner's own computation of the joint angles (the
paper's "time taken to generate the joint angles"), after one warm-up run; sampling the path and
the error diagnostics are not timed.
"""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kr5sim.files import atomic_path, write_text
from kr5sim.paths import Path as CartesianPath
from kr5sim.paths import sample
from kr5sim.planners import Plan, plan
from kr5sim.robot import KR5
from kr5sim.summary import format_table
from kr5sim.tasks import paper_circle, paper_line

# The paper's Table 3: steps -> (line error [mm], line time [s], circle error [mm], circle time [s]).
PAPER_TABLE3 = {
    100: (6.49, 0.508, 19.42, 0.534),
    200: (3.25, 0.941, 9.87, 0.957),
    400: (1.86, 1.770, 4.73, 1.821),
    600: (1.01, 2.606, 3.47, 2.663),
    800: (0.89, 3.465, 2.43, 3.502),
}
# The paper's Table 4 (100 steps): criterion -> (line [s], circle [s]).
PAPER_TABLE4 = {
    "all": (4.338, 4.468),
    "first3": (4.319, 4.341),
    "weighted": (4.338, 4.423),
    "manipulability": (4.412, 4.452),
}
PAPER_ANALYTIC_ERROR_MM = 1e-13
CRITERION_TITLES = {
    "all": "minimum deviation, all joints (eq. 6)",
    "first3": "minimum deviation, first three (eq. 7)",
    "weighted": "weighted deviation (eq. 8)",
    "manipulability": "manipulability, start pose only (eq. 9)",
}
ANALYTIC_STEPS = 100
FIGURE = "figure5.png"


@dataclass(frozen=True)
class PaperResult:
    """The reproduced experiments: `report` is the JSON object; `plans` the plans behind Figure 5,
    keyed by (path name, planner, steps)."""

    report: dict[str, Any]
    plans: dict[tuple[str, str, int], Plan]


def _timed(robot: KR5, path: CartesianPath, steps: int, planner: str, criterion: str, repeats: int) -> Plan:
    """Plan once to warm up, then `repeats` times; the returned plan carries the median time."""
    samples = sample(path, steps=steps)
    plan(robot, samples, planner, criterion)
    runs = [plan(robot, samples, planner, criterion) for _ in range(repeats)]
    median = float(np.median([p.elapsed_s for p in runs]))
    first = runs[0]
    return Plan(**{**first.__dict__, "elapsed_s": median})


def run(repeats: int = 5, robot: KR5 | None = None) -> PaperResult:
    """Run every experiment of the paper's section 3 (b6 = 0, the paper's end-effector point)."""
    robot = robot or KR5()
    paths = {"line": paper_line(), "circle": paper_circle()}
    plans: dict[tuple[str, str, int], Plan] = {}
    table3 = []
    for steps in PAPER_TABLE3:
        row: dict[str, Any] = {"steps": steps}
        for name, path in paths.items():
            p = _timed(robot, path, steps, "jacobian", "all", repeats)
            plans[(name, "jacobian", steps)] = p
            row[name] = {
                "error_final_mm": float(p.pos_error[-1] * 1e3),
                "error_max_mm": float(p.pos_error.max() * 1e3),
                "time_s": p.elapsed_s,
            }
        table3.append(row)
    table4 = []
    for criterion in PAPER_TABLE4:
        entry: dict[str, Any] = {"criterion": criterion}
        for name, path in paths.items():
            p = _timed(robot, path, ANALYTIC_STEPS, "analytic", criterion, repeats)
            plans[(name, f"analytic-{criterion}", ANALYTIC_STEPS)] = p
            entry[f"{name}_s"] = p.elapsed_s
        table4.append(entry)
    analytic = {name: plans[(name, "analytic-all", ANALYTIC_STEPS)] for name in paths}
    beyond = {}
    for planner in ("clik", "pinv"):
        for name, path in paths.items():
            p = _timed(robot, path, ANALYTIC_STEPS, planner, "all", repeats)
            beyond[f"{planner}_{name}"] = {
                "error_final_mm": float(p.pos_error[-1] * 1e3),
                "error_max_mm": float(p.pos_error.max() * 1e3),
                "ori_err_max_deg": float(np.degrees(p.ori_error.max())),
                "time_s": p.elapsed_s,
            }
    # the open-loop error depends on where it starts: eq. 14 from every usable branch of the line's start
    line_100 = sample(paths["line"], steps=100)
    start_branches = {
        label: float(plan(robot, line_100, "jacobian", q_start=q).pos_error[-1] * 1e3)
        for label, q in robot.solutions(line_100.pose[0]).items()
    }
    report = {
        "table3": table3,
        "table4": table4,
        "analytic_error_mm": {name: float(p.pos_error.max() * 1e3) for name, p in analytic.items()},
        "beyond_paper": beyond,
        "paper": {
            "table3": [
                {
                    "steps": steps,
                    "line": {"error_mm": v[0], "time_s": v[1]},
                    "circle": {"error_mm": v[2], "time_s": v[3]},
                }
                for steps, v in PAPER_TABLE3.items()
            ],
            "table4": [{"criterion": c, "line_s": v[0], "circle_s": v[1]} for c, v in PAPER_TABLE4.items()],
            "analytic_error_mm": PAPER_ANALYTIC_ERROR_MM,
        },
        "setup": {
            "tool_offset_m": robot.tool_offset,
            "jacobian_start_branch": {name: plans[(name, "jacobian", 100)].labels[0] for name in paths},
            "line_100_error_mm_by_start_branch": start_branches,
            "line_length_m": paths["line"].length,
            "circle_length_m": paths["circle"].length,
            "repeats": repeats,
            "timing": "median planner time for the joint angles, one thread, after one warm-up run",
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "python": platform.python_version(),
            "numpy": np.__version__,
        },
    }
    return PaperResult(report=report, plans=plans)


def _ratio(ours: float, theirs: float) -> str:
    return f"{ours / theirs:.2f}" if theirs else "-"


def tables_text(report: dict[str, Any]) -> str:
    """Tables 3 and 4 and the analytic error, paper beside ours, as Markdown tables."""
    out = []
    for name in ("line", "circle"):
        rows = []
        for row, (steps, paper) in zip(report["table3"], PAPER_TABLE3.items(), strict=True):
            ours = row[name]
            err_p, time_p = (paper[0], paper[1]) if name == "line" else (paper[2], paper[3])
            rows.append(
                [
                    str(steps),
                    f"{err_p:.2f}",
                    f"{ours['error_final_mm']:.2f}",
                    f"{ours['error_max_mm']:.2f}",
                    _ratio(ours["error_final_mm"], err_p),
                    f"{time_p:.3f}",
                    f"{ours['time_s'] * 1e3:.2f}",
                    f"{time_p / ours['time_s']:.0f}x",
                ]
            )
        out.append(f"Table 3, {name} (Jacobian inverse, eq. 14, open loop)\n")
        out.append(
            format_table(
                [
                    "steps",
                    "paper err [mm]",
                    "ours final [mm]",
                    "ours max [mm]",
                    "ratio",
                    "paper time [s]",
                    "ours [ms]",
                    "speed-up",
                ],
                rows,
            )
        )
        out.append("")
    rows = []
    for entry in report["table4"]:
        line_p, circle_p = PAPER_TABLE4[entry["criterion"]]
        rows.append(
            [
                CRITERION_TITLES[entry["criterion"]],
                f"{line_p:.3f}",
                f"{entry['line_s'] * 1e3:.2f}",
                f"{line_p / entry['line_s']:.0f}x",
                f"{circle_p:.3f}",
                f"{entry['circle_s'] * 1e3:.2f}",
                f"{circle_p / entry['circle_s']:.0f}x",
            ]
        )
    out.append(f"Table 4 (analytic IK, {ANALYTIC_STEPS} steps: IK plus selection)\n")
    out.append(
        format_table(
            [
                "criterion",
                "paper line [s]",
                "ours [ms]",
                "speed-up",
                "paper circle [s]",
                "ours [ms]",
                "speed-up",
            ],
            rows,
            left=1,
        )
    )
    err = report["analytic_error_mm"]
    out.append("")
    out.append(
        f"Analytic IK position error, max along the path: line {err['line']:.1e} mm, circle "
        f"{err['circle']:.1e} mm (paper: of the order of {PAPER_ANALYTIC_ERROR_MM:.0e} mm)"
    )
    return "\n".join(out)


def _differences(report: dict[str, Any]) -> list[str]:
    """Where our numbers differ from the paper's, and why: every claim is decided by the measured values."""
    t3 = {row["steps"]: row for row in report["table3"]}
    line = [t3[n]["line"]["error_final_mm"] for n in PAPER_TABLE3]
    circle = [t3[n]["circle"]["error_final_mm"] for n in PAPER_TABLE3]
    paper_line_err = [v[0] for v in PAPER_TABLE3.values()]
    ours_scaled = [e * n for e, n in zip(line, PAPER_TABLE3, strict=True)]
    paper_scaled = [e * n for e, n in zip(paper_line_err, PAPER_TABLE3, strict=True)]
    speedups = [PAPER_TABLE3[n][1] / t3[n]["line"]["time_s"] for n in PAPER_TABLE3]
    t4 = [PAPER_TABLE4[e["criterion"]][0] / e["line_s"] for e in report["table4"]]
    start = report["setup"]["jacobian_start_branch"]["line"]
    by_start = report["setup"]["line_100_error_mm_by_start_branch"]
    t4_all = [e[key] for e in report["table4"] for key in ("line_s", "circle_s")]
    circle_dev = max(abs(c / v[2] - 1) for c, v in zip(circle, PAPER_TABLE3.values(), strict=True))
    one_over_n = max(ours_scaled) / min(ours_scaled) < 1.02
    at_end = all(
        row[name]["error_final_mm"] >= 0.999 * row[name]["error_max_mm"]
        for row in report["table3"]
        for name in ("line", "circle")
    )
    analytic = max(report["analytic_error_mm"].values())
    out = [
        f"- **Circle errors {'agree with' if circle_dev <= 0.1 else 'differ from'}** the paper's: by at most"
        f" {circle_dev * 100:.0f}% ({circle[0]:.2f} mm against {PAPER_TABLE3[100][2]} mm at 100 steps).",
        f"- **Line errors are {'smaller' if line[0] < paper_line_err[0] else 'larger'}** ({line[0]:.2f} mm"
        f" against {paper_line_err[0]} mm at 100 steps) and"
        + (" fall as 1/N" if one_over_n else " do not fall exactly as 1/N")
        + " (the first-order error of an open-loop Euler step falls as 1/N): error x steps is"
        f" {min(ours_scaled):.0f}-{max(ours_scaled):.0f} mm here, {min(paper_scaled):.0f}-"
        f"{max(paper_scaled):.0f} mm in the paper's line column. The open-loop error depends on the start"
        f" configuration: we start on `{start}`, the branch nearest the home pose; the line's usable"
        f" branches give {min(by_start.values()):.2f}-{max(by_start.values()):.2f} mm at 100 steps. The"
        " paper does not state its start configuration, so we cannot tell whether that is the cause.",
        "- **The open-loop error is "
        + ("largest at the end of the path** in every run: the final and the maximum error coincide."
           if at_end else "not always largest at the end**: see the final and maximum columns.")
        + " The paper reports one error per run; we take it to be the final one.",
        f"- **Times are {min(speedups):.0f}-{max(speedups):.0f}x (Table 3) and {min(t4):.0f}-{max(t4):.0f}x"
        " (Table 4) shorter**: the paper ran MATLAB on an i7-3770 (2012); we time numpy code on one"
        " core here, IK batched over all samples. Speed-ups depend on the machine. The four criteria"
        f" take {min(t4_all) * 1e3:.2f}-{max(t4_all) * 1e3:.2f} ms here (the paper: 4.32-4.47 s).",
        f"- **The analytic error is {analytic:.1e} mm**, "
        + (f"of the same order as the paper's {PAPER_ANALYTIC_ERROR_MM:.0e} mm: rounding only."
           if analytic < 10 * PAPER_ANALYTIC_ERROR_MM
           else f"above the paper's {PAPER_ANALYTIC_ERROR_MM:.0e} mm.")
    ]  # fmt: skip
    return out


def report_markdown(result: PaperResult, figure: str | None = FIGURE) -> str:
    """The report as Markdown: setup, the tables beside the paper's, the differences, the figure."""
    rep = result.report
    setup = rep["setup"]
    beyond_rows = [
        [key.replace("_", " "), f"{v['error_final_mm']:.2e}", f"{v['error_max_mm']:.2e}",
         f"{v['ori_err_max_deg']:.2f}", f"{v['time_s'] * 1e3:.2f}"]
        for key, v in rep["beyond_paper"].items()
    ]  # fmt: skip
    parts = [
        "# The paper's experiments, reproduced by kr5sim",
        "",
        'Made by `kr5sim paper`. Paper: "Robot Manipulation through Inverse Kinematics", section 3.',
        f"Line: {setup['line_length_m']:.4f} m, [0.8, -0.4, 1, 0, 0, pi] to [0.6, 0.4, 1, 0, 0, pi]. Circle:"
        f" {setup['circle_length_m']:.4f} m, centre (0.8, 0, 0.9) m, radius 0.3 m, vertical axis, start"
        " (1.1, 0, 0.9) counter-clockwise seen from above (the start is our choice). b6 ="
        f" {setup['tool_offset_m']} m (the paper's end-effector point is the wrist centre). Jacobian runs"
        " start on the analytic branch nearest the home pose (line:"
        f" `{setup['jacobian_start_branch']['line']}`, circle: `{setup['jacobian_start_branch']['circle']}`)."
        f" Times: {setup['timing']}, {setup['repeats']}"
        f" repeats; Python {setup['python']}, numpy {setup['numpy']}, {setup['machine']}.",
        "",
        "```",
        tables_text(rep),
        "```",
        "",
        "## Where our numbers differ from the paper's, and why",
        "",
        *_differences(rep),
        "",
        f"## Beyond the paper ({ANALYTIC_STEPS} steps)",
        "",
        "`clik`: closed loop on the pose error with damped least squares; `pinv`: eq. 15 on the"
        " position-only task with a joint-limit-avoidance null-space term (orientation left free; with"
        " b6 = 0 the position depends on joints 1-3 only, so the position error equals eq. 14's).",
        "",
        "```",
        format_table(
            ["planner, path", "final [mm]", "max [mm]", "ori max [deg]", "time [ms]"], beyond_rows, left=1
        ),
        "```",
    ]
    if figure:
        parts += ["", "## Figure 5: position error versus step", "", f"![Figure 5]({figure})"]
    if rep.get("videos"):
        parts += [
            "",
            "## Videos: the MuJoCo simulation",
            "",
            "`kr5sim run` defaults (25 Hz, 0.25 m/s with 1 m/s^2 ramps, linear interpolation, servo pd-id):"
            " the desired path in blue, the end-effector's trail coloured by tracking error (green 0,"
            " red 2 mm and above), the target as a white crosshair.",
            "",
        ]
        for key, v in rep["videos"].items():
            name, planner = key.split("_")
            parts.append(
                f"- [{name}, {planner}]({v['file']}): max {v['pos_err_max_mm']:.2f} mm,"
                f" rms {v['pos_err_rms_mm']:.2f} mm"
            )
    return "\n".join(parts) + "\n"


def plot_figure5(result: PaperResult, target: str | Path) -> Path:
    """Error versus step like the paper's Figure 5 (a-d), as a PNG written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True)
    floor = 1e-16  # [mm] exact zeros drawn at this floor on the log scale
    for col, name in enumerate(("line", "circle")):
        ana = result.plans[(name, "analytic-all", ANALYTIC_STEPS)]
        ax = axes[0, col]
        ax.semilogy(np.maximum(ana.pos_error * 1e3, floor), color="tab:green")
        ax.set_title(f"({'ac'[col]}) {name}, analytic IK ({ANALYTIC_STEPS} steps; exact 0 drawn at 1e-16)")
        ax.set_ylim(floor / 10, max(1e-9, 10 * float(ana.pos_error.max()) * 1e3))
        ax = axes[1, col]
        for steps in PAPER_TABLE3:
            jac = result.plans[(name, "jacobian", steps)]
            ax.plot(jac.pos_error * 1e3, label=f"{steps} steps")
        ax.set_title(f"({'bd'[col]}) {name}, Jacobian inverse (eq. 14)")
        ax.legend()
        for ax in axes[:, col]:
            ax.set_xlabel("step k")
            ax.set_ylabel("position error [mm]")
            ax.grid(True, alpha=0.3)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
    return Path(target)


VIDEO_RUNS = [(name, planner) for name in ("line", "circle") for planner in ("analytic", "jacobian")]


def render_videos(out_dir: str | Path, progress: bool = False) -> dict[str, dict[str, Any]]:
    """Simulate the paper's line and circle with the analytic and the Jacobian planner (the `kr5sim
    run` defaults: 25 Hz, 0.25 m/s, 1 m/s^2 ramps, linear, pd-id) and render each to an MP4.

    Returns {"<path>_<planner>": {"file", "pos_err_max_mm", "pos_err_rms_mm"}}.
    """
    from kr5sim import render, sim

    out = {}
    for name, planner in VIDEO_RUNS:
        log = sim.run(name, planner)
        key = f"{name}_{planner}"
        target = render.write_video(log, Path(out_dir) / f"{key}.mp4", progress=progress)
        out[key] = {
            "file": target.name,
            "pos_err_max_mm": log.summary["pos_err_max_mm"],
            "pos_err_rms_mm": log.summary["pos_err_rms_mm"],
        }
    return out


def write_report(
    result: PaperResult, out_dir: str | Path, videos: dict[str, dict[str, Any]] | None = None
) -> list[Path]:
    """Write report.md, report.json and figure5.png into `out_dir` (with links to `videos`, made by
    `render_videos`, if given); returns the paths written."""
    out = Path(out_dir)
    if videos:
        result.report["videos"] = videos
    figure = plot_figure5(result, out / FIGURE)
    md = write_text(out / "report.md", report_markdown(result))
    js = write_text(out / "report.json", json.dumps(result.report, indent=2, allow_nan=False) + "\n")
    return [md, js, figure] + [out / v["file"] for v in (videos or {}).values()]
