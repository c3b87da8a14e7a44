"""mink beside the paper's methods: max / rms position error [mm] on the paper's line and circle, ideal
and realistic plant, 10 / 25 / 50 Hz (linear interpolation, the default servo, 0.25 m/s with 1 m/s^2
ramps: `kr5sim run`'s defaults).

Run:  .venv/bin/python benchmarks/mink_table.py [--paths line circle] [--plants ideal realistic]
      [--rates 10 25 50] [--smoke]
      .venv/bin/python benchmarks/mink_table.py --gains 5 10 20 40   (mink's gain [1/s], both plants)
(--smoke: --paths line --plants ideal --rates 10)

mink is the `mink` extra (pip install 'kr5sim[mink]'): without it the table leaves its row out and says
so in one line; --gains needs it (one line and exit 2).

Rows: the planners analytic (first3), jacobian (the paper's eq. 14), pinv and clik, precomputed (open
loop); the controllers resolved-rate and clik in the loop (from the measured state); mink in the loop
(kr5sim.sim.mink_controller, its default options). Every cell is one `kr5sim.run`, seeded (the
realistic plant's noise is seeded), so the table is the same on every run; a run that stops says so.
"""

from __future__ import annotations

import argparse
import time

import _common

from kr5sim import RunConfig, run

ROWS = [  # (row label, planner, controller)
    ("analytic (first3), planned", "analytic", "precomputed"),
    ("eq. 14 (`jacobian`), planned", "jacobian", "precomputed"),
    ("pinv, planned", "pinv", "precomputed"),
    ("clik, planned", "clik", "precomputed"),
    ("`--controller resolved-rate`", "analytic", "resolved-rate"),
    ("`--controller clik`", "analytic", "clik"),
    ("`--controller mink`", "analytic", "mink"),
]
PATHS = ("line", "circle")
PLANTS = ("ideal", "realistic")
RATES = (10, 25, 50)


def cell(path: str, planner: str, controller: str, plant: str, rate: int, **options: float) -> str:
    """'max / rms' [mm] of one run, or why it stopped."""
    config = RunConfig(
        path=path, planner=planner, controller=controller, plant=plant, rate=rate, controller_options=options
    )
    try:
        s = run(config).summary
    except Exception as exc:  # a method that cannot follow: say why in the cell
        return f"stops: {type(exc).__name__}"
    text = f"{s['pos_err_max_mm']:.2f} / {s['pos_err_rms_mm']:.2f}"
    return text if s["stopped"] is None else f"{text} (stopped)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gains", type=float, nargs="+", help="instead: mink's gain [1/s], one row each")
    parser.add_argument("--paths", nargs="+", choices=PATHS, default=list(PATHS))
    parser.add_argument("--plants", nargs="+", choices=PLANTS, default=list(PLANTS))
    parser.add_argument("--rates", type=int, nargs="+", default=list(RATES), help="[Hz]")
    args = _common.parse(parser, paths=["line"], plants=["ideal"], rates=[10])
    start = time.perf_counter()
    heads = [f"{plant}, {rate} Hz" for plant in args.plants for rate in args.rates]
    if args.gains:
        _common.require("mink", "mink")
        for path in args.paths:
            print(f"\nmink on the paper's {path} by its gain: max / rms position error [mm]\n")
            print("| gain [1/s] | " + " | ".join(heads) + " |\n|---|" + "---|" * len(heads))
            for gain in args.gains:
                cells = [
                    cell(path, "analytic", "mink", plant, rate, gain=gain)
                    for plant in args.plants
                    for rate in args.rates
                ]
                print(f"| {gain:g} | " + " | ".join(cells) + " |", flush=True)
        return
    rows = ROWS if _common.optional("mink", "mink", "its row left out") else ROWS[:-1]
    for path in args.paths:
        print(f"\nthe paper's {path}: max / rms position error [mm]\n")
        print("| method | " + " | ".join(heads) + " |")
        print("|---|" + "---|" * len(heads))
        for label, planner, controller in rows:
            cells = [
                cell(path, planner, controller, plant, rate) for plant in args.plants for rate in args.rates
            ]
            print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    runs = len(args.paths) * len(rows) * len(heads)
    print(f"\n({runs} runs in {time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
