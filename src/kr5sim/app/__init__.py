"""What users run: `run` (path to simulated log in one call), the paper's experiments and report,
plan export, terminal text, and the `kr5sim` command line (`cli`). Names load on first use."""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from kr5sim.app.export import write_plan
    from kr5sim.app.pipeline import DEFAULT_ACCEL, run

_EXPORTS = {
    "DEFAULT_ACCEL": "kr5sim.app.pipeline",
    "run": "kr5sim.app.pipeline",
    "write_plan": "kr5sim.app.export",
}

__all__ = ["DEFAULT_ACCEL", "run", "write_plan"]


def __getattr__(name: str) -> Any:
    """Load a public name from its module on first use."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'kr5sim.app' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value
