"""The README's tracking-error table: both planner families x 10/25/50 Hz x hold/linear, both paper paths.

Run:  .venv/bin/python benchmarks/tracking_table.py [--speed 0.25] [--accel 1.0] [--servo pd-id]
      .venv/bin/python benchmarks/tracking_table.py --testbed [--speed 0.25]
      [--paths line circle] [--rates 10 25 50 (--testbed: 10 25)] [--smoke]
(--smoke: --paths line --rates 10)

Every cell is one `kr5sim.run` (planner jacobian = eq. 14 open loop, analytic = first3), printed
as max / rms end-effector position error [mm] over the whole run, as a Markdown table. A second table
compares the servo modes on both paper paths at 25 Hz with linear interpolation; a third the paper's
constant speed. `--testbed` prints instead every planner and controller on the ideal and the
realistic plant, and what each of the realistic plant's assumptions does alone.
"""

import argparse
from dataclasses import fields, replace
from pathlib import Path

import _common

from kr5sim import run
from kr5sim.sim import DEFAULT_SERVO, PRESETS, SERVOS, PlantOptions

ROOT = Path(__file__).resolve().parents[1]
PATHS = ("line", "circle")
RUNS = [  # (row label, planner, controller, options)
    *[(f"`--planner {p}`", p, "precomputed", {}) for p in ("analytic", "jacobian", "pinv", "clik")],
    *[(f"`--controller {c}`", "analytic", c, {}) for c in ("analytic", "jacobian", "resolved-rate", "clik")],
    ("`examples/dls_controller.py`", "analytic", f"{ROOT}/examples/dls_controller.py:DampedLeastSquares", {}),
]


def cell(s):
    return f"{s['pos_err_max_mm']:.2f} / {s['pos_err_rms_mm']:.2f} / {s['pos_err_final_mm']:.2f}"


def testbed(speed, paths=PATHS, rates=(10, 25)):
    """Planners and controllers x ideal / realistic plant x `paths`, at `rates` [Hz]; then the realistic
    plant's assumptions one at a time."""
    for rate in rates:
        print(f"\n{rate} Hz, linear, {speed} m/s with 1 m/s^2 ramps; max / rms / final position error [mm]\n")
        heads = [f"{path}, {plant}" for path in paths for plant in ("ideal", "realistic")]
        print("| planner or controller | " + " | ".join(heads) + " |\n|---|" + "---|" * len(heads))
        for label, planner, controller, options in RUNS:
            cells = []
            for path in paths:
                for plant in ("ideal", "realistic"):
                    try:
                        s = run(
                            path,
                            planner=planner,
                            rate=rate,
                            speed=speed,
                            controller=controller,
                            plant=plant,
                            controller_options=options,
                        ).summary
                        cells.append(cell(s))
                    except Exception as exc:  # a planner that cannot follow: say why in the cell
                        cells.append(f"stops: {type(exc).__name__}")
            print(f"| {label} | " + " | ".join(cells) + " |")
    real, ideal = PRESETS["realistic"], PlantOptions()
    print(f"\nthe realistic plant's assumptions alone (line, 25 Hz, {speed} m/s; max / rms / final [mm])\n")
    print("| plant | `--planner analytic` | `--controller resolved-rate` |\n|---|---|---|")
    changed = [
        f.name
        for f in fields(PlantOptions)
        if f.name not in ("name", "seed") and getattr(real, f.name) != getattr(ideal, f.name)
    ]
    for name in ["ideal", *changed, "realistic"]:
        if name in ("ideal", "realistic"):
            plant = PRESETS[name]
        else:
            plant = replace(ideal, name=name, **{name: getattr(real, name)})
        cells = [
            cell(run("line", rate=25, speed=speed, controller=c, plant=plant).summary)
            for c in ("precomputed", "resolved-rate")
        ]
        print(f"| {name} | " + " | ".join(cells) + " |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=0.25)
    parser.add_argument("--accel", type=float, default=1.0)
    parser.add_argument("--servo", default=DEFAULT_SERVO, choices=SERVOS)
    parser.add_argument("--testbed", action="store_true", help="planners and controllers x plants")
    parser.add_argument("--paths", nargs="+", choices=PATHS, default=list(PATHS))
    parser.add_argument("--rates", type=int, nargs="+", help="[Hz] (default 10 25 50; --testbed: 10 25)")
    args = _common.parse(parser, paths=["line"], rates=[10])
    if args.testbed:
        return testbed(args.speed, args.paths, args.rates or (10, 25))
    rates, paths = args.rates or (10, 25, 50), args.paths
    header = "| path | planner | " + " | ".join(f"{r} Hz hold | {r} Hz linear" for r in rates) + " |"
    print(f"servo {args.servo}, {args.speed} m/s, {args.accel} m/s^2 ramps; max / rms position error [mm]\n")
    print(header)
    print("|" + "---|" * (2 + 2 * len(rates)))
    for path in paths:
        for planner in ("analytic", "jacobian"):
            cells = []
            for rate in rates:
                for interp in ("hold", "linear"):
                    s = run(
                        path,
                        planner=planner,
                        criterion="first3",
                        rate=rate,
                        speed=args.speed,
                        accel=args.accel,
                        interp=interp,
                        servo=args.servo,
                    ).summary
                    cells.append(f"{s['pos_err_max_mm']:.2f} / {s['pos_err_rms_mm']:.2f}")
            print(f"| {path} | {planner} | " + " | ".join(cells) + " |")
    print("\nservo modes, the paper paths, analytic first3, 25 Hz, linear; max / rms / final [mm]\n")
    print("| servo | " + " | ".join(paths) + " |\n|---|" + "---|" * len(paths))
    for servo in SERVOS:
        cells = []
        for path in paths:
            s = run(path, speed=args.speed, accel=args.accel, servo=servo).summary
            cells.append(
                f"{s['pos_err_max_mm']:.3f} / {s['pos_err_rms_mm']:.3f} / {s['pos_err_final_mm']:.4f}"
            )
        print(f"| `{servo}` | " + " | ".join(cells) + " |")
    print("\nthe paper's constant speed (accel 0), analytic first3, linear; max / rms [mm]\n")
    print("| servo | " + " | ".join(f"{path} {r} Hz" for r in rates for path in paths) + " |")
    print("|" + "---|" * (1 + len(paths) * len(rates)))
    for servo in ("pd-ff-g", "pd-id"):
        cells = []
        for rate in rates:
            for path in paths:
                s = run(path, rate=rate, speed=args.speed, accel=0, servo=servo).summary
                cells.append(f"{s['pos_err_max_mm']:.2f} / {s['pos_err_rms_mm']:.2f}")
        print(f"| `{servo}` | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
