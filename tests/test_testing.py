"""kr5sim.testing and its pytest plugin, used as a user would: fixtures, assert_tracks and its
failure output, the seeded random sweep, and a user's test file run by pytest."""

from __future__ import annotations

import pytest

import kr5sim
from kr5sim.testing import TrackingFailure, assert_tracks, random_lines

pytest_plugins = ["pytester"]


def test_assert_tracks_passes_a_good_run_and_explains_a_bad_one(kr5_paths, kr5_artifacts) -> None:
    log = kr5sim.run(kr5_paths["line"])
    assert_tracks(log, max_mm=0.5, rms_mm=0.1)
    with pytest.raises(TrackingFailure) as failure:
        assert_tracks(log, max_mm=0.05, plot_dir=kr5_artifacts)
    message = str(failure.value)
    worst = failure.value.worst
    assert f"tracking error {log.pos_err_mm[worst]:.4g} mm at t = {log.t[worst]:.4f} s" in message
    assert "limit 0.05 mm" in message and "desired TCP [mm]" in message and "reached TCP [mm]" in message
    assert failure.value.plot is not None and failure.value.plot.stat().st_size > 1000
    assert log.pos_err_mm[worst] == log.pos_err_mm.max() > 0.05
    with pytest.raises(TrackingFailure, match=r"rms .* \(limit 0\.001\)"):
        assert_tracks(log, max_mm=10.0, rms_mm=0.001)


def test_random_lines_are_seeded_and_reachable(kr5_robot) -> None:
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
