"""The README's tracking-error table: both planner families x 10/25/50 Hz x hold/linear, both paper paths.

Run:  .venv/bin/python benchmarks/tracking_table.py [--speed 0.25] [--accel 1.0] [--servo pd-id]

Every cell is one `kr5sim.run` (planner jacobian = eq. 14 open loop, analytic = first3), printed
as max / rms end-effector position error [mm] over the whole run, as a Markdown table. A second table
compares the servo modes on both paper paths at 25 Hz with linear interpolation; a third the paper's
constant speed.
"""

import argparse

from kr5sim import run
from kr5sim.sim import DEFAULT_SERVO, SERVOS


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=0.25)
    parser.add_argument("--accel", type=float, default=1.0)
    parser.add_argument("--servo", default=DEFAULT_SERVO, choices=SERVOS)
    args = parser.parse_args()
    rates = (10, 25, 50)
    header = "| path | planner | " + " | ".join(f"{r} Hz hold | {r} Hz linear" for r in rates) + " |"
    print(f"servo {args.servo}, {args.speed} m/s, {args.accel} m/s^2 ramps; max / rms position error [mm]\n")
    print(header)
    print("|" + "---|" * (2 + 2 * len(rates)))
    for path in ("line", "circle"):
        for planner in ("analytic", "jacobian"):
            cells = []
            for rate in rates:
                for interp in ("hold", "linear"):
                    s = run(path, planner, "first3", rate, speed=args.speed, accel=args.accel, interp=interp,
                            servo=args.servo).summary  # fmt: skip
                    cells.append(f"{s['pos_err_max_mm']:.2f} / {s['pos_err_rms_mm']:.2f}")
            print(f"| {path} | {planner} | " + " | ".join(cells) + " |")
    print("\nservo modes, the paper paths, analytic first3, 25 Hz, linear; max / rms / final [mm]\n")
    print("| servo | line | circle |\n|---|---|---|")
    for servo in SERVOS:
        cells = []
        for path in ("line", "circle"):
            s = run(path, speed=args.speed, accel=args.accel, servo=servo).summary
            cells.append(
                f"{s['pos_err_max_mm']:.3f} / {s['pos_err_rms_mm']:.3f} / {s['pos_err_final_mm']:.4f}"
            )
        print(f"| `{servo}` | " + " | ".join(cells) + " |")
    print("\nthe paper's constant speed (accel 0), analytic first3, linear; max / rms [mm]\n")
    print("| servo | " + " | ".join(f"line {r} Hz | circle {r} Hz" for r in rates) + " |")
    print("|" + "---|" * (1 + 2 * len(rates)))
    for servo in ("pd-ff-g", "pd-id"):
        cells = []
        for rate in rates:
            for path in ("line", "circle"):
                s = run(path, rate=rate, speed=args.speed, accel=0, servo=servo).summary
                cells.append(f"{s['pos_err_max_mm']:.2f} / {s['pos_err_rms_mm']:.2f}")
        print(f"| `{servo}` | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
