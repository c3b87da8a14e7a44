"""kr5sim's pytest plugin (entry point `pytest11`: `kr5sim`): fixtures for testing IK methods in the
simulation. Options: `--kr5-seed N` seeds `kr5_random_paths` (default 0); `--kr5-artifacts=DIR` (or
the ini option `kr5_artifacts`, relative to the rootdir) is where `kr5_artifacts` puts each test's
plots (default `kr5-artifacts/` under pytest's rootdir: kept after the run, unlike pytest's temporary
folders, of which only the last 3 are). Give the option with "=": pytest finds its rootdir before it
knows plugins' options, so in `--kr5-artifacts DIR` an existing DIR outside the project counts as a
test path and moves the rootdir."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

ARTIFACTS = "kr5-artifacts"  # the default folder of the plots, under pytest's rootdir


def pytest_addoption(parser: Any) -> None:
    group = parser.getgroup("kr5sim")
    group.addoption("--kr5-seed", type=int, default=0, help="seed of kr5sim's kr5_random_paths fixture")
    group.addoption(
        "--kr5-artifacts",
        metavar="DIR",
        default=None,
        help=f"folder of kr5sim's failure plots, a subfolder per test (default: rootdir/{ARTIFACTS})",
    )
    parser.addini("kr5_artifacts", f"kr5sim's plot folder, relative to the rootdir (default {ARTIFACTS})")


def artifacts_root(config: Any) -> Path:
    """The `--kr5-artifacts` folder (relative to where pytest was started), else the ini option's
    (relative to the rootdir), else rootdir/kr5-artifacts."""
    given = config.getoption("--kr5-artifacts")
    if given is not None:
        return (Path(config.invocation_params.dir) / Path(given).expanduser()).resolve()
    return (Path(config.rootpath) / Path(config.getini("kr5_artifacts") or ARTIFACTS).expanduser()).resolve()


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
def kr5_artifacts(request: Any) -> Path:
    """A folder for `assert_tracks`' plots: `--kr5-artifacts` / the test's node id (made a safe name);
    made only when a plot is written; the plots an earlier run left there are removed first."""
    from kr5sim.files import safe_name

    folder = artifacts_root(request.config) / safe_name(request.node.nodeid)
    for old in folder.glob("tracking_*.png"):  # an earlier run's: a plot there is this run's failure
        old.unlink(missing_ok=True)
    return folder
