"""kr5sim.testing and its pytest plugin, used as a user would: fixtures, assert_tracks and its
failure output, the seeded random sweep, and a user's test file run by pytest."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image

import kr5sim
from kr5sim.files import safe_name
from kr5sim.testing import TrackingFailure, assert_tracks, random_lines

pytest_plugins = ["pytester"]


def test_assert_tracks_passes_a_good_run_and_explains_a_bad_one(kr5_paths, tmp_path) -> None:
    """A run within its limits passes; one over them fails with its worst moment, a plot and the rms."""
    log = kr5sim.run(kr5_paths["line"])
    assert_tracks(log, max_mm=0.5, rms_mm=0.1)
    with pytest.raises(TrackingFailure) as failure:
        assert_tracks(log, max_mm=0.05, plot_dir=tmp_path)
    message = str(failure.value)
    worst = failure.value.worst
    assert f"tracking error {log.pos_err_mm[worst]:.4g} mm at t = {log.t[worst]:.4f} s" in message
    assert "limit 0.05 mm" in message and "desired TCP [mm]" in message and "reached TCP [mm]" in message
    assert failure.value.plot is not None and failure.value.plot.stat().st_size > 1000
    assert failure.value.controller == "precomputed" and "line (analytic, 25 Hz)" in message
    assert log.pos_err_mm[worst] == log.pos_err_mm.max() > 0.05
    with pytest.raises(TrackingFailure, match=r"rms .* \(limit 0\.001\)"):
        assert_tracks(log, max_mm=10.0, rms_mm=0.001)


def test_random_lines_are_seeded_and_reachable(kr5_robot) -> None:
    """The same seed gives the same lines, another seed others; each plans with the analytic IK."""
    a, b, c = random_lines(4, 7, kr5_robot), random_lines(4, 7, kr5_robot), random_lines(4, 8, kr5_robot)
    starts = [[p.segments[0].start for p in paths] for paths in (a, b, c)]
    assert all((x == y).all() for x, y in zip(starts[0], starts[1], strict=True))
    assert not all((x == y).all() for x, y in zip(starts[0], starts[2], strict=True))
    for path in a:
        kr5sim.plan(kr5_robot, kr5sim.sample(path, steps=50), "analytic")  # no UnreachableError


def test_the_analytic_planner_tracks_random_lines(kr5_random_paths, kr5_artifacts) -> None:
    """The sweep a user would write for their own method: every line within 1 mm at 25 Hz (measured on
    2026-12-15 with seeds 0, 1, 2: 0.18-0.66 mm, the largest where a line starts near a joint limit)."""
    for path in kr5_random_paths:
        assert_tracks(kr5sim.run(path, rate=25), max_mm=1.0, plot_dir=kr5_artifacts)


def test_a_users_test_file_uses_the_plugin(pytester) -> None:
    """A user's file gets the fixtures and --kr5-seed; a failing assert_tracks names its plot."""
    pytester.makepyfile(
        """
        import kr5sim
        from kr5sim.testing import assert_tracks

        def test_clik_tracks(kr5_paths, kr5_artifacts, kr5_robot, kr5_scene):
            assert kr5_scene.nu == 6
            assert_tracks(kr5sim.run(kr5_paths["circle"], planner="clik", rate=50), max_mm=0.5)

        def test_too_strict(kr5_paths, kr5_artifacts):
            assert_tracks(kr5sim.run(kr5_paths["line"]), max_mm=1e-4, plot_dir=kr5_artifacts)
        """
    )
    result = pytester.runpytest("-p", "no:cacheprovider", "--kr5-seed", "3")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*TrackingFailure: line (analytic, 25 Hz): tracking error*", "*plot: *"])


USER_TESTS = """
import kr5sim
from kr5sim.testing import assert_tracks


def test_jacobian_controller(kr5_paths, kr5_artifacts):
    log = kr5sim.run(kr5_paths["line"], rate=10, controller="jacobian")
    assert_tracks(log, max_mm=1.0, plot_dir=kr5_artifacts)
"""


def _png_title(path: Path) -> str:
    """The "Title" text of a PNG that assert_tracks wrote."""
    with Image.open(path) as image:
        return str(image.info["Title"])


def test_a_failure_names_the_controller_and_its_plot_survives(pytester) -> None:
    """A controller in the loop that tracks badly fails with its name in the message, pytest shows the
    user's line and none of kr5sim's, and the plot is in rootdir/kr5-artifacts/<test>/, titled with
    the node id, the path and the controller."""
    pytester.makepyfile(test_user=USER_TESTS)
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(
        [
            ">*assert_tracks(log, max_mm=1.0, plot_dir=kr5_artifacts)",
            "E*TrackingFailure: line (controller 'jacobian' in the loop, started by analytic, 10 Hz):*",
        ]
    )
    output = result.stdout.str()
    assert "raise TrackingFailure" not in output and "kr5sim/testing/checks.py" not in output
    folder = pytester.path / "kr5-artifacts" / safe_name("test_user.py::test_jacobian_controller")
    plot = folder / "tracking_line_jacobian.png"
    assert f"plot: {plot}" in output and plot.stat().st_size > 1000
    node, run = _png_title(plot).split("\n")
    assert node == "test_user.py::test_jacobian_controller"
    assert run == "path 'line', controller 'jacobian' (started by planner analytic)"


def test_kr5_artifacts_option_moves_the_plots_and_a_pass_clears_them(pytester, tmp_path) -> None:
    """--kr5-artifacts DIR puts the plots there, not under the rootdir; a later passing run of the
    same test removes its stale plot."""
    pytester.makepyfile(test_user=USER_TESTS)
    target = tmp_path / "kept"
    pytester.runpytest("-p", "no:cacheprovider", f"--kr5-artifacts={target}").assert_outcomes(failed=1)
    plot = target / safe_name("test_user.py::test_jacobian_controller") / "tracking_line_jacobian.png"
    assert plot.is_file() and not (pytester.path / "kr5-artifacts").exists()
    pytester.makepyfile(test_user=USER_TESTS.replace("max_mm=1.0", "max_mm=100.0"))
    pytester.runpytest("-p", "no:cacheprovider", f"--kr5-artifacts={target}").assert_outcomes(passed=1)
    assert not plot.exists()


def test_the_ini_option_names_the_folder_under_the_rootdir(pytester) -> None:
    """`kr5_artifacts = plots/here` in the ini file puts the plots under rootdir/plots/here."""
    pytester.makeini("[pytest]\nkr5_artifacts = plots/here\n")
    pytester.makepyfile(test_user=USER_TESTS)
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(failed=1)
    folder = pytester.path / "plots" / "here" / safe_name("test_user.py::test_jacobian_controller")
    assert [p.name for p in folder.iterdir()] == ["tracking_line_jacobian.png"]
