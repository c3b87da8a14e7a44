"""Collision checking (kr5sim.sim.collisions): the arm's capsules against the floor, obstacles and
each other, through MuJoCo's mj_geomDistance; distances checked against hand computations from the
DH frames (KR5.frames), pairs against what mj_collision itself considers."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from kr5sim import KR5, InputError
from kr5sim.geometry import make_pose
from kr5sim.kinematics import offset_tool
from kr5sim.sim.collisions import (
    CollisionChecker,
    Obstacle,
    checked_pairs,
    collision_scene,
    contacts,
    describe,
    first_collision,
    obstacle_from_table,
)

HOME = np.deg2rad([0.0, 90.0, 0.0, 0.0, 0.0, 0.0])
WRIST_IN_FLOOR = np.deg2rad([0.0, 30.0, -40.0, 0.0, 0.0, 0.0])  # flange 45 mm below the floor
FOLDED = np.deg2rad([0.0, 180.0, 100.0, 0.0, 0.0, 0.0])  # upper arm back, forearm folded onto link 1
UNFOLDED = np.deg2rad([0.0, 180.0, 40.0, 0.0, 0.0, 0.0])  # the same arm, forearm raised
ARM = KR5()  # b6 = 0: frame 6 at the wrist centre


def capsule_axis(q: np.ndarray, body: int, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """A link's capsule axis end points [m] from the DH frames: body link<i> is DH frame i-1 turned
    about its z, and each capsule lies along that z from z0 to z1."""
    frame = ARM.frames(q)[body - 1]
    return frame[:3, 3] + z0 * frame[:3, 2], frame[:3, 3] + z1 * frame[:3, 2]


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    u = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + u * (b - a))))


def considered(model: mujoco.MjModel) -> set[tuple[int, int]]:
    """The geom pairs mj_collision tests: with 10 m margins every one of them reports a contact."""
    wide = copy.copy(model)
    wide.geom_margin[:] = 10.0
    data = mujoco.MjData(wide)
    mujoco.mj_forward(wide, data)
    return {(min(c.geom1, c.geom2), max(c.geom1, c.geom2)) for c in data.contact[: data.ncon]}


def test_pairs_are_those_mj_collision_considers_plus_obstacles_against_the_base() -> None:
    plain = collision_scene(None)
    assert {tuple(sorted(p)) for p in checked_pairs(plain)} == considered(plain)
    crate = Obstacle("crate", "box", (0.1, 0.1, 0.1), make_pose([1.0, 0.5, 0.3], np.eye(3)))
    drum = Obstacle("drum", "cylinder", (0.2, 0.3), make_pose([1.1, 0.5, 0.3], np.eye(3)))  # on the crate
    model = collision_scene(None, (crate,))  # (with two, 10 m margins upset MuJoCo's midphase)
    ours = {tuple(sorted(p)) for p in checked_pairs(model)}
    base_id = model.body("base").id
    base = [g for g in range(model.ngeom) if model.geom_bodyid[g] == base_id and model.geom_contype[g]]
    extra = {tuple(sorted((base[0], model.geom("obstacle:crate").id)))}
    assert ours == considered(model) | extra  # MuJoCo skips two fixed geoms
    names = CollisionChecker(obstacles=(crate, drum)).pairs
    assert "base/obstacle:crate" in names and "base/floor" not in names
    assert not [n for n in names if n.count("obstacle:") == 2 or ("floor" in n and "obstacle" in n)]
    assert "link1/base" not in names and "link2/link1" not in names and "link6/link4" not in names
    assert {"link3/link1", "link5/base", "link6/floor", "link6/obstacle:crate"} <= set(names)


def test_home_is_clear_with_positive_floor_clearance() -> None:
    report = CollisionChecker().check(HOME)
    assert not report.colliding[0] and report.distance[0] > 0.05
    floor = [k for k, name in enumerate(report.pairs) if name.endswith("/floor")]
    assert report.distances[0, floor].min() > 0.15
    assert first_collision(report) is None
    assert describe(report, 0).startswith("sample 0: clear, closest")


def test_wrist_in_the_floor_collides_with_the_hand_computed_depth() -> None:
    flange = KR5(tool_offset=0.115).fk(WRIST_IN_FLOOR)[2, 3]
    assert flange < -0.02 and ARM.frames(WRIST_IN_FLOOR)[2][2, 3] > 0.5  # the elbow high, the flange down
    assert ARM.within_limits(WRIST_IN_FLOOR)
    report = CollisionChecker().check(np.stack([HOME, WRIST_IN_FLOOR]))
    assert report.colliding.tolist() == [False, True]
    assert report.pair[1] == "link6/floor"
    a, b = capsule_axis(WRIST_IN_FLOOR, 6, 0.06, 0.1)
    assert report.distance[1] == pytest.approx(min(a[2], b[2]) - 0.045, abs=1e-6)
    assert first_collision(report) == 1
    text = describe(report, 1, t=0.48)
    assert text == f"sample 1 (t = 0.480 s): link6 hits floor, depth {-1e3 * report.distance[1]:.1f} mm"


def test_a_folded_arm_collides_with_itself_and_raising_it_clears_it() -> None:
    assert ARM.within_limits(np.stack([FOLDED, UNFOLDED])).all()
    report = CollisionChecker().check(np.stack([FOLDED, UNFOLDED]))
    assert report.colliding.tolist() == [True, False]
    assert report.pair[0] == "link3/link1" and report.distance[0] < -0.01
    assert "hits link1" in describe(report, 0)


def test_an_obstacle_at_the_tcp_collides_and_removing_it_clears_it() -> None:
    tool = offset_tool(0.115)
    tcp = KR5(tool=tool).fk(HOME)
    box = Obstacle("box", "box", (0.05, 0.05, 0.05), tcp)
    hit = CollisionChecker(tool.frame6, (box,)).check(HOME)
    assert hit.colliding[0] and hit.pair[0].endswith("/obstacle:box") and hit.distance[0] < -0.04
    assert not CollisionChecker(tool.frame6).check(HOME).colliding[0]


def test_sphere_and_box_distances_match_a_hand_computation() -> None:
    a, b = capsule_axis(HOME, 4, 0.2, 0.53)  # link4's capsule, radius 0.06: along x at z = 1.12 m
    centre = np.array([0.5, 0.03, 1.12 + 0.06 + 0.05 + 0.04])
    ball = Obstacle("ball", "sphere", (0.05,), make_pose(centre, np.eye(3)))
    under = 1.12 - 0.045 - 0.02 - 0.05  # a slab whose top is 20 mm under link6's capsule
    slab = Obstacle("slab", "box", (0.2, 0.2, 0.05), make_pose([0.88, 0.0, under], np.eye(3)))
    report = CollisionChecker(obstacles=(ball, slab)).check(HOME)
    got = dict(zip(report.pairs, report.distances[0], strict=True))
    assert got["link4/obstacle:ball"] == pytest.approx(segment_distance(centre, a, b) - 0.11, abs=1e-6)
    top = under + 0.05
    for body, (z0, z1), radius in ((6, (0.06, 0.1), 0.045), (5, (-0.03, 0.03), 0.05), (4, (0.2, 0.53), 0.06)):
        p, r = capsule_axis(HOME, body, z0, z1)
        assert got[f"link{body}/obstacle:slab"] == pytest.approx(min(p[2], r[2]) - radius - top, abs=1e-6)
    assert report.pair[0] == "link4/obstacle:slab" and report.distance[0] == pytest.approx(0.005, abs=1e-6)


def test_margin_flags_a_clearance_below_it() -> None:
    clearance = float(CollisionChecker().check(HOME).distance[0])
    assert 0.05 < clearance < 0.2
    assert CollisionChecker(margin=clearance + 1e-3).check(HOME).colliding[0]
    near = CollisionChecker(margin=clearance + 1e-3).check(HOME)
    assert "inside the margin" in describe(near, 0)
    assert not CollisionChecker(margin=clearance - 1e-3).check(HOME).colliding[0]


def test_far_pairs_report_distmax() -> None:
    report = CollisionChecker(distmax=0.3).check(HOME)
    assert report.distances.max() == 0.3
    assert report.distances[0, report.pairs.index("link6/floor")] == 0.3  # 1.1 m up


def test_obstacles_render_and_collide_like_the_arm_and_scenes_are_cached() -> None:
    ball = Obstacle("ball", "sphere", (0.1,), make_pose([1.0, 0.0, 0.5], np.eye(3)))
    tool = offset_tool(0.1)
    model = collision_scene(tool.frame6, (ball,))
    assert collision_scene(tool.frame6, (ball,)) is model
    g = model.geom("obstacle:ball").id
    assert model.geom_group[g] in (0, 1, 2) and 0 < model.geom_rgba[g, 3] < 1
    arm = [k for k in range(model.ngeom) if model.geom_bodyid[k] and model.geom_contype[k]]
    assert all(model.geom_contype[g] & model.geom_conaffinity[k] for k in arm)
    assert all(model.geom_contype[k] & model.geom_conaffinity[g] for k in arm)
    assert model.site("ee").pos[2] == pytest.approx(0.1)


def test_contacts_after_a_step_name_the_pair_with_depth_and_force() -> None:
    model = collision_scene(None, ())
    data = mujoco.MjData(model)
    data.qpos[:] = WRIST_IN_FLOOR
    mujoco.mj_forward(model, data)
    found = contacts(model, data)
    floor = [c for c in found if c[:2] == ("link6", "floor")]
    assert floor and all(depth > 0 and force >= 0 for _, _, depth, force in floor)
    assert sum(force for *_, force in floor) > 100.0  # [N] the floor pushes the wrist out
    depth = -CollisionChecker().check(WRIST_IN_FLOOR).distance[0]
    assert max(c[2] for c in floor) == pytest.approx(depth, abs=1e-9)
    data.qpos[:] = HOME
    mujoco.mj_forward(model, data)
    assert contacts(model, data) == []


def test_obstacle_from_a_task_table() -> None:
    box = obstacle_from_table({"shape": "box", "size": [0.2, 0.3, 0.1], "pose": [1, 0, 0.2, 90, 0, 0]}, "a")
    assert box.size == (0.2, 0.3, 0.1)
    assert np.allclose(box.matrix[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert np.allclose(box.matrix[:3, 3], [1, 0, 0.2])
    post = obstacle_from_table({"shape": "cylinder", "size": [0.1, 0.4], "position": [0.5, 0.5, 0.4]}, "p")
    assert post.shape == "cylinder" and np.allclose(post.matrix[:3, :3], np.eye(3))


@pytest.mark.parametrize(
    ("table", "arg"),
    [
        ({"size": [0.1], "pose": [0, 0, 0, 0, 0, 0]}, "obstacles.x"),
        ({"shape": "cone", "size": [0.1], "pose": [0, 0, 0, 0, 0, 0]}, "obstacles.x.shape"),
        ({"shape": "box", "size": [0.1, 0.1], "pose": [0, 0, 0, 0, 0, 0]}, "obstacles.x.size"),
        ({"shape": "box", "size": [0.1, -0.1, 0.1], "pose": [0, 0, 0, 0, 0, 0]}, "obstacles.x.size"),
        ({"shape": "sphere", "size": ["big"], "pose": [0, 0, 0, 0, 0, 0]}, "obstacles.x.size"),
        ({"shape": "sphere", "size": [0.1], "pose": [0, 0, 0]}, "obstacles.x.pose"),
        ({"shape": "sphere", "size": [0.1]}, "obstacles.x"),
        (
            {"shape": "sphere", "size": [0.1], "position": [0, 0, 0], "orientation": [0, 0]},
            "obstacles.x.orientation",
        ),
        ({"shape": "sphere", "size": [0.1], "pose": [0, 0, 0, 0, 0, 0], "colour": "red"}, "obstacles.x"),
    ],
)
def test_bad_task_tables_name_the_key(table: dict[str, object], arg: str) -> None:
    with pytest.raises(InputError) as info:
        obstacle_from_table(table, "x")
    assert info.value.arg == arg


def test_obstacle_validation() -> None:
    shear = np.eye(4)
    shear[0, 1] = 0.5
    cases = [
        (dict(name="", shape="box", size=(1, 1, 1)), "name"),
        (dict(name="a", shape="cone", size=(1,)), "shape"),
        (dict(name="a", shape="sphere", size=(0.0,)), "size"),
        (dict(name="a", shape="cylinder", size=(0.1, np.inf)), None),
        (dict(name="a", shape="sphere", size=(0.1,), pose=shear), "pose"),
        (dict(name="a", shape="sphere", size=(0.1,), pose=np.eye(3)), None),
    ]
    for kwargs, arg in cases:
        with pytest.raises(InputError) as info:
            Obstacle(**kwargs)  # type: ignore[arg-type]
        assert info.value.arg == arg, kwargs
    twice = (Obstacle("a", "sphere", (0.1,)),) * 2
    with pytest.raises(InputError, match="names must differ"):
        CollisionChecker(obstacles=twice)
    with pytest.raises(InputError):
        CollisionChecker(margin=-0.01)
