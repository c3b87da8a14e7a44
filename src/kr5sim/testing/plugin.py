"""kr5sim's pytest plugin (entry point `pytest11`: `kr5sim`): fixtures for testing IK methods in the
simulation. The option `--kr5-seed N` seeds `kr5_random_paths` (default 0)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest


def pytest_addoption(parser: Any) -> None:
    parser.addoption("--kr5-seed", type=int, default=0, help="seed of kr5sim's kr5_random_paths fixture")


@pytest.fixture(scope="session")
def kr5_robot() -> Any:
    """`kr5sim.KR5()`: the paper's end-effector point (b6 = 0)."""
    from kr5sim import KR5

    return KR5()


@pytest.fixture(scope="session")
def kr5_scene() -> Any:
    """The compiled MuJoCo scene of the default plant (`kr5sim.Plant().model`)."""
    from kr5sim import Plant

    return Plant().model


@pytest.fixture(scope="session")
def kr5_paths() -> dict[str, Any]:
    """The paper's paths as `kr5sim run` times them: {"line", "circle"}, 0.25 m/s, 1 m/s^2 ramps."""
    from kr5sim.planning import paper_circle, paper_line

    return {"line": paper_line(accel=1.0), "circle": paper_circle(accel=1.0)}


@pytest.fixture
def kr5_random_paths(request: Any, kr5_robot: Any) -> list[Any]:
    """Eight reachable 0.3 m lines (`kr5sim.testing.random_lines`) seeded by `--kr5-seed`."""
    from kr5sim.testing import random_lines

    return random_lines(8, request.config.getoption("--kr5-seed"), kr5_robot)


@pytest.fixture
def kr5_artifacts(tmp_path: Path) -> Path:
    """A folder for `assert_tracks`' plots: this test's tmp_path / "kr5sim"."""
    return tmp_path / "kr5sim"
