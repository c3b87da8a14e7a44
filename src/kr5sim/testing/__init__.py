"""kr5sim.testing: check a method's simulated tracking error in a few lines of pytest.

    import kr5sim
    from kr5sim.testing import assert_tracks

    def test_my_method_tracks_the_paper_line(kr5_paths, kr5_artifacts):
        log = kr5sim.run(kr5_paths["line"], planner="clik", rate=50)
        assert_tracks(log, max_mm=0.5, plot_dir=kr5_artifacts)

The pytest plugin (`kr5sim.testing.plugin`, registered as the `pytest11` entry point `kr5sim`, so it
loads wherever kr5sim is installed) gives the fixtures `kr5_robot`, `kr5_scene`, `kr5_paths`,
`kr5_random_paths` (seeded with `--kr5-seed`) and `kr5_artifacts` (a folder per test under
`--kr5-artifacts DIR`, default `kr5-artifacts/` under pytest's rootdir, where failure plots stay).
`safe_name` turns user data (a task's name, a controller, a node id) into a safe file name.
"""

from kr5sim.files import safe_name
from kr5sim.testing.checks import TrackingFailure, assert_tracks, random_lines

__all__ = ["TrackingFailure", "assert_tracks", "random_lines", "safe_name"]
