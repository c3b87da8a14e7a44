"""What the benchmark scripts share: MuJoCo's GL backend chosen first, the optional extras' and
rendering's checks, and `--smoke` (each script at its smallest size).

Import it before anything that may import mujoco: importing it imports kr5sim, which sets MUJOCO_GL
for this process (egl, else osmesa, where the user did not), so that every script runs headless.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from types import ModuleType

import kr5sim  # noqa: F401  (first: it chooses MUJOCO_GL before anything imports mujoco)

PACKAGES = {"py_opw_kinematics": "py-opw-kinematics", "distributed": "dask[distributed]"}  # module -> package


def script() -> str:
    """The running script's file name (for messages)."""
    return Path(sys.argv[0]).name or "benchmark"


def missing(module: str, extra: str, error: ImportError) -> str:
    """The one line saying that `module` is not installed (or why it did not import: `error`) and the
    pip command that brings its `extra`."""
    line = f"{script()} needs {PACKAGES.get(module, module)}: pip install 'kr5sim[{extra}]'"
    return line if error.name == module else f"{line} ({module} did not import: {error})"


def optional(module: str, extra: str, left_out: str) -> ModuleType | None:
    """`module` imported, or None after one line on stderr naming it, its extra and what is `left_out`."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        print(f"{missing(module, extra, error)}; {left_out}", file=sys.stderr)
        return None


def require(module: str, extra: str) -> ModuleType:
    """`module` imported, or one line on stderr naming it and the pip command of its `extra`, and exit 2."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        print(missing(module, extra, error), file=sys.stderr)
        raise SystemExit(2) from None


def render_problem() -> str | None:
    """Why this process cannot render (MUJOCO_GL disabled or unusable, no GL library), or None."""
    from kr5sim.viz import gl

    return gl.problem


def require_rendering() -> None:
    """Where this process cannot render, one line on stderr saying why and what to do, and exit 2."""
    problem = render_problem()
    if problem:
        print(f"{script()} cannot render: {problem}", file=sys.stderr)
        raise SystemExit(2)


def parse(parser: argparse.ArgumentParser, **smoke: object) -> argparse.Namespace:
    """The command line's arguments; with `--smoke` (added here) the `smoke` values replace theirs: the
    script at its smallest size, in seconds, to check that it runs (its numbers then mean little)."""
    parser.add_argument(
        "--smoke",
        action="store_true",
        help="the smallest size, in seconds (the smoke test's; numbers mean little)",
    )
    args = parser.parse_args()
    if args.smoke:
        for name, value in smoke.items():
            setattr(args, name, value)
    return args
