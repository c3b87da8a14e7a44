"""`kr5sim iso9283` and the run summary's path-normal deviation."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import cKDTree  # toppra's dependency

import kr5sim
from kr5sim.app import iso9283
from kr5sim.app.cli import main
from kr5sim.errors import InputError
from kr5sim.planning import CartesianPath, Circle, Line, parse_task
from kr5sim.sim.recorder import path_distance


def _brute(path: CartesianPath, points: np.ndarray, n: int = 200_001) -> np.ndarray:
    """The distance to the nearest of n evenly spaced points of the path [m] (a k-d tree of them)."""
    dense, _, _, _ = path.evaluate(np.linspace(0.0, path.length, n))
    distance, _ = cKDTree(dense[:, :3, 3]).query(points)
    return np.asarray(distance)


def test_path_distance_matches_dense_sampling_on_lines_and_arcs() -> None:
    """The nearest point per line and arc agrees with a dense sampling of a line-plus-arc path."""
    down = np.diag([1.0, -1.0, -1.0])
    a, b = np.eye(4), np.eye(4)
    a[:3, :3] = b[:3, :3] = down
    a[:3, 3], b[:3, 3] = (0.8, -0.2, 1.0), (0.8, 0.1, 1.0)
    arc = Circle(np.array([0.8, 0.1, 0.9]), 0.1, np.array([1.0, 0.0, 0.0]), b, sweep=np.pi)
    path = CartesianPath((Line(a, b), arc), np.array([0.2]))
    points = np.random.default_rng(1).normal([0.8, 0.0, 0.95], 0.15, (200, 3))
    assert path_distance(path, points) == pytest.approx(_brute(path, points), abs=2e-6)


def test_path_distance_on_a_ptp_move_is_its_tcp_curve() -> None:
    """On a PTP move the distance is to its TCP curve, within the chords' sagitta."""
    p = iso9283.test_poses()
    path = parse_task(iso9283._task(p["P2"], [("ptp", p["P4"])]))
    points = np.random.default_rng(2).normal(p["P1"], 0.1, (50, 3))
    assert path_distance(path, points) == pytest.approx(_brute(path, points, 20_001), abs=2e-5)


def test_summary_path_deviation_on_the_realistic_line() -> None:
    """The summary's path-normal deviation equals the dense sampling's and is below the time-based error."""
    log = kr5sim.run(path="line", plant="realistic")
    s = log.summary
    brute = _brute(log.path, np.asarray(log.ee_pos)) * 1e3
    assert s["path_dev_max_mm"] == pytest.approx(brute.max(), abs=1e-4)
    assert s["path_dev_rms_mm"] == pytest.approx(np.sqrt(np.mean(brute**2)), abs=1e-4)
    assert s["path_dev_max_mm"] < s["pos_err_max_mm"]
    assert s["path_dev_rms_mm"] < s["pos_err_rms_mm"]


def test_poses_lie_on_the_measuring_plane_at_a_tenth_of_its_diagonals() -> None:
    """P2-P5 are 10 % of the diagonal from the corners, and P1 is the cube's centre."""
    p = iso9283.test_poses()
    side = iso9283.CUBE_SIDE_M
    diagonal = side * np.sqrt(3)
    assert np.linalg.norm(p["P2"] - p["P4"]) == pytest.approx(0.8 * diagonal)
    assert np.linalg.norm(p["P3"] - p["P5"]) == pytest.approx(0.8 * diagonal)
    assert p["P1"] == pytest.approx(iso9283.CUBE_CENTRE_M)
    assert (p["P2"] + p["P4"]) / 2 == pytest.approx(p["P1"])


def test_pose_characteristics_of_known_scatter() -> None:
    """AP is the mean's offset and RP_l the mean distance plus 3 S, both in mm."""
    offsets = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]) * 1e-5 + [2e-4, 0, 0]
    rotations = np.broadcast_to(np.eye(3), (4, 3, 3))
    c = iso9283.pose_characteristics(offsets, rotations, np.zeros(3), np.eye(3))
    assert c["AP_P"] == pytest.approx(0.2)
    assert c["APx"] == pytest.approx(0.2)
    assert c["RP_l"] == pytest.approx(0.01)  # every distance 0.01 mm: S_l = 0
    assert c["RPa"] == pytest.approx(0.0)


def test_corner_characteristics_of_a_rounded_corner() -> None:
    """A path that cuts the corner by 1 mm and overshoots 2 mm gives CR 1 mm and CO 2 mm."""
    first = np.stack([np.zeros(50), np.linspace(-0.1, -0.001, 50), np.zeros(50)], axis=1)
    bump = np.array([[0.001, 0.0, 0.002], [0.01, 0.0, 0.0]])
    second = np.stack([np.linspace(0.02, 0.1, 20), np.zeros(20), np.zeros(20)], axis=1)
    cr, co = iso9283.corner_characteristics(
        np.vstack([first, bump, second]), np.zeros(3), np.array([1.0, 0, 0])
    )
    assert cr == pytest.approx(1.0)
    assert co == pytest.approx(2.0)


def test_protocol_refuses_one_cycle() -> None:
    """A repeatability needs two cycles at least."""
    with pytest.raises(InputError, match="2 cycles"):
        iso9283.Protocol(cycles=1)


def test_ideal_plant_repeats_exactly(capsys: pytest.CaptureFixture[str]) -> None:
    """On the ideal plant every cycle is the same: RP and RT are 0; --json prints every characteristic."""
    code = main(["iso9283", "--plant", "ideal", "--cycles", "2", "--speeds", "100", "--loads", "5", "--json"])
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    (c,) = report["conditions"]
    for key in ("AP_P", "RP_l", "AD_P", "RD", "t_stab_s", "OV", "AT_P", "RT_l", "CR", "CO"):
        assert np.isfinite(c[key])
    assert c["RP_l"] == pytest.approx(0.0, abs=1e-9)
    assert c["RT_l"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow
def test_realistic_plant_is_seeded_and_writes_its_set(tmp_path: Path) -> None:
    """The realistic plant's report repeats for a seed, differs for another, and is written whole."""
    small = {"cycles": 2, "speeds_pct": (100.0,), "loads_kg": (0.5,)}
    one = iso9283.run_protocol(iso9283.Protocol(seed=3, **small))
    again = iso9283.run_protocol(iso9283.Protocol(seed=3, **small))
    other = iso9283.run_protocol(iso9283.Protocol(seed=4, **small))
    assert one["conditions"][0]["RP_l"] == again["conditions"][0]["RP_l"] > 0
    assert one["conditions"][0]["RP_l"] != other["conditions"][0]["RP_l"]
    written = iso9283.write_report(one, tmp_path)
    assert [p.name for p in written] == list(iso9283.FILES)
    assert json.loads(written[0].read_text())["conditions"][0]["RP_l"] == one["conditions"][0]["RP_l"]
    assert "RP_l" in written[1].read_text()


def test_stabilisation_time_and_overshoot_of_a_damped_approach() -> None:
    """Out of a 0.04 mm band last at 0.5 s, arrived at 0.2 s, 0.1 mm past the pose: t 0.3 s, OV 0.1 mm."""
    t = np.arange(0.0, 2.0, 0.002)
    x = np.where(t < 0.2, -1.0, np.where(t < 0.3, 0.0, np.where(t < 0.5, 0.1, 0.0)))  # [mm] along x
    log = SimpleNamespace(t=t, ee_pos=np.stack([x * 1e-3, np.zeros_like(t), np.zeros_like(t)], axis=1))
    stab, ov = iso9283.stabilisation(log, 0.2, 0.04)  # type: ignore[arg-type]
    assert stab == pytest.approx(0.3, abs=0.003)
    assert ov == pytest.approx(0.1)
    log.ee_pos[:, 0] = np.minimum(log.ee_pos[:, 0], 0.0)  # never past the pose
    assert iso9283.stabilisation(log, 0.2, 0.04)[1] == 0.0  # type: ignore[arg-type]


@pytest.mark.slow
def test_standard_cycles_on_the_realistic_plant() -> None:
    """The standard's 30 cycles at full speed and rated load give a non-zero RP and AT, all finite."""
    report = iso9283.run_protocol(iso9283.Protocol(speeds_pct=(100.0,), loads_kg=(iso9283.RATED_KG,)))
    (c,) = report["conditions"]
    assert report["setup"]["cycles"] == 30 and report["setup"]["path_cycles"] == 10
    assert c["RP_l"] > 0 and c["AT_P"] > 0 and c["RT_l"] > 0
    assert all(np.isfinite(row["RP_l"]) for row in c["poses"].values())
