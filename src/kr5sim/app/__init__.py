"""What users run: `run` (path to simulated log in one call), the paper's experiments and report,
plan export, terminal text, and the `kr5sim` command line (`cli`). Names load on first use."""

from typing import TYPE_CHECKING

from kr5sim.lazy import loader

if TYPE_CHECKING:
    from kr5sim.app.export import write_plan
    from kr5sim.app.pipeline import DEFAULT_ACCEL, run

_EXPORTS = {
    "DEFAULT_ACCEL": "kr5sim.app.pipeline",
    "run": "kr5sim.app.pipeline",
    "write_plan": "kr5sim.app.export",
}

__all__ = ["DEFAULT_ACCEL", "run", "write_plan"]


__getattr__ = loader("kr5sim.app", globals(), _EXPORTS)
