"""What users run: `run` (path to simulated log in one call), the paper's experiments and report,
plan export, terminal text, and the `kr5sim` command line (`cli`)."""

from kr5sim.app.export import write_plan
from kr5sim.app.pipeline import DEFAULT_ACCEL, run

__all__ = ["DEFAULT_ACCEL", "run", "write_plan"]
