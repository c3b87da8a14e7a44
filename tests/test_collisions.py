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
    obstacles_of,
)

HOME = np.deg2rad([0.0, 90.0, 0.0, 0.0, 0.0, 0.0])
WRIST_IN_FLOOR = np.deg2rad([0.0, 30.0, -40.0, 0.0, 0.0, 0.0])  # flange 45 mm below the floor
FOLDED = np.deg2rad([0.0, 180.0, 100.0, 0.0, 0.0, 0.0])  # upper arm back, forearm folded onto link 1
UNFOLDED = np.deg2rad([0.0, 180.0, 40.0, 0.0, 0.0, 0.0])  # the same arm, forearm raised
ARM = KR5()  # b6 = 0: frame 6 at the wrist centre


def lowest_points(q: np.ndarray, bodies: tuple[str, ...]) -> float:
    """The lowest z [m] of the named links' collision geoms at q, from their frames and sizes by hand:
    a box's lowest vertex, a cylinder's lowest rim point."""
    model = collision_scene(None)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    lowest = np.inf
    for g in range(model.ngeom):
        if model.body(model.geom_bodyid[g]).name not in bodies or not model.geom_contype[g]:
            continue
        centre, rot, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            low = centre[2] - np.abs(rot[2]) @ size
        else:  # a cylinder: its axis is the geom's z
            tilt = abs(rot[2, 2])
            low = centre[2] - tilt * size[1] - size[0] * np.sqrt(max(0.0, 1.0 - tilt**2))
        lowest = min(lowest, float(low))
    return lowest


def considered(model: mujoco.MjModel) -> set[tuple[int, int]]:
    """The body pairs mj_collision tests: with 10 m margins their geoms report contacts (MuJoCo's
    midphase keeps one geom pair per body pair at such margins, so bodies are compared)."""
    wide = copy.copy(model)
    wide.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_MIDPHASE
    wide.geom_margin[:] = 10.0
    data = mujoco.MjData(wide)
    mujoco.mj_forward(wide, data)
    bodies = [
        tuple(sorted((int(wide.geom_bodyid[c.geom1]), int(wide.geom_bodyid[c.geom2]))))
        for c in data.contact[: data.ncon]
    ]
    return set(bodies)


def body_pairs(model: mujoco.MjModel) -> set[tuple[int, int]]:
    """The body pairs of the checker's geom pairs."""
    return {
        tuple(sorted((int(model.geom_bodyid[a]), int(model.geom_bodyid[b])))) for a, b in checked_pairs(model)
    }


def test_pairs_are_those_mj_collision_considers_plus_obstacles_against_the_base() -> None:
    plain = collision_scene(None)
    assert body_pairs(plain) == considered(plain)
    crate = Obstacle("crate", "box", (0.1, 0.1, 0.1), make_pose([1.0, 0.5, 0.3], np.eye(3)))
    drum = Obstacle("drum", "cylinder", (0.2, 0.3), make_pose([1.1, 0.5, 0.3], np.eye(3)))  # on the crate
    model = collision_scene(None, (crate,))  # (with two, 10 m margins upset MuJoCo's midphase)
    extra = {tuple(sorted((model.body("base").id, int(model.geom_bodyid[model.geom("obstacle:crate").id]))))}
    assert body_pairs(model) == considered(model) | extra  # MuJoCo skips two fixed geoms
    names = CollisionChecker(obstacles=(crate, drum)).pairs
    assert "base/obstacle:crate" in names and "base/floor" not in names
    assert not [n for n in names if n.count("obstacle:") == 2 or ("floor" in n and "obstacle" in n)]
    assert "link1/base" not in names and "link2/link1" not in names and "link6/link4" not in names
    assert {"link3/link1", "link5/base", "link6/floor", "link6/obstacle:crate"} <= set(names)


def test_home_is_clear_with_positive_floor_clearance() -> None:
    report = CollisionChecker().check(HOME)
    assert not report.colliding[0] and report.distance[0] > 0.03  # link4 to link2's elbow housing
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
    assert report.pair[1].endswith("/floor")
    assert report.distance[1] == pytest.approx(
        lowest_points(WRIST_IN_FLOOR, ("link4", "link5", "link6")), abs=1e-6
    )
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


def test_a_slab_under_the_arm_is_as_far_as_its_lowest_point_by_hand() -> None:
    """A wide slab whose top is 20 mm under the moving links' lowest point (computed by hand from the
    geoms' frames and sizes) is 20 mm away, from that link."""
    wrist = ("link4", "link5", "link6")  # over x = 0.4 .. 1.2 m at home, under the slab's reach below
    top = lowest_points(HOME, wrist) - 0.020
    slab = Obstacle("slab", "box", (0.4, 0.4, 0.05), make_pose([0.8, 0.0, top - 0.05], np.eye(3)))
    report = CollisionChecker(obstacles=(slab,)).check(HOME)
    slab_pairs = [k for k, name in enumerate(report.pairs) if name.split("/")[0] in wrist and "slab" in name]
    assert report.distances[0, slab_pairs].min() == pytest.approx(0.020, abs=1e-6)


def test_margin_flags_a_clearance_below_it() -> None:
    clearance = float(CollisionChecker().check(HOME).distance[0])
    assert 0.03 < clearance < 0.2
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


def test_a_task_files_obstacles_are_the_checkers() -> None:
    from kr5sim.planning import parse_task

    task = {
        "start": [0.9, -0.3, 0.9, 0, 0, 180],
        "moves": [{"type": "line", "to": [0.9, -0.3, 0.75, 0, 0, 180]}],
        "obstacles": {"a": {"shape": "box", "size": [0.2, 0.3, 0.1], "pose": [1, 0, 0.2, 90, 0, 0]}},
    }
    (box,) = obstacles_of(parse_task(task))
    assert box.name == "a" and box.size == (0.2, 0.3, 0.1)
    assert np.allclose(box.matrix[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert np.allclose(box.matrix[:3, 3], [1, 0, 0.2])
    assert obstacles_of(None) == ()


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
