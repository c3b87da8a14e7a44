"""Selection criteria pick what their equations say; paths stay on one branch, joint 4 never jumps."""

from __future__ import annotations

import numpy as np
import pytest

from kr5sim import CRITERIA, KR5, InputError, UnreachableError, make_pose, pose_from_vector
from kr5sim.selection import deviation_cost, mass_weights, pick

# Deviations from q_prev = 0, built so that each criterion has its own winner (see each comment).
CANDIDATES = np.array(
    [
        [0.5, 0, 0, 0, 0, 0],  # A: all = 0.25 (best), first3 0.25, weighted 0.069, linf 0.5
        [0, 0, 0.2, 0.35, 0.35, 0.35],  # B: all 0.4075, first3 = 0.04 (best), weighted 0.04, linf 0.35
        [0.3, 0.3, 0.3, 0, 0, 0],  # C: all 0.27, first3 0.27, weighted 0.168, linf = 0.3 (best)
        [0.36, 0, 0, 0.25, 0.25, 0.25],  # D: all 0.3171, first3 0.1296, weighted = 0.0359 (best), linf 0.36
    ]
)


@pytest.mark.parametrize(("criterion", "winner"), [("all", 0), ("first3", 1), ("weighted", 3), ("linf", 2)])
def test_each_criterion_picks_its_equation_minimum(criterion: str, winner: int) -> None:
    """eq. 6, 7, 8 and the L-infinity rule each choose their own candidate."""
    weights = mass_weights(KR5().link_masses)
    np.testing.assert_allclose(weights, [20 / 38, 20 / 26, 1.0])
    cost = deviation_cost(CANDIDATES, np.zeros(6), criterion, weights)
    assert pick(cost, np.ones(4, dtype=bool)) == winner


def test_pick_respects_usable_mask_and_ties() -> None:
    """Unusable candidates are skipped, ties go to the lowest slot, none usable gives -1."""
    cost = np.array([1.0, 0.5, 0.5, 0.1])
    assert pick(cost, np.array([True, True, True, False])) == 1
    assert pick(cost, np.zeros(4, dtype=bool)) == -1
    with pytest.raises(InputError, match="unknown selection criterion"):
        KR5().follow(np.eye(4)[None], criterion="fastest")


def smooth_joint_path(n: int) -> np.ndarray:
    """A smooth joint-space path away from singularities (theta5 in 0.5..1.0 rad)."""
    s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, n))[:, None]
    qa = np.array([-0.6, 1.2, -0.2, -0.5, 0.5, 0.3])
    qb = np.array([0.7, 1.6, 0.3, 0.6, 1.0, -0.8])
    return qa + (qb - qa) * s


def test_smooth_path_stays_on_one_branch() -> None:
    """1000 samples solved pose by pose with `all` keep one branch and recover the joint path."""
    robot = KR5(tool_offset=0.115)
    q_path = smooth_joint_path(1000)
    path = robot.follow(robot.fk(q_path), q_start=q_path[0], criterion="all")
    assert len(set(path.slot.tolist())) == 1 and not path.branch_change.any()
    np.testing.assert_allclose(path.q, q_path, atol=1e-9)


def test_joint4_crossing_180_deg_has_no_2pi_jump() -> None:
    """theta4 going 150 -> 210 deg is followed continuously (no jump to -150 deg)."""
    robot = KR5(tool_offset=0.115)
    q_path = np.tile(np.array([0.2, 1.4, 0.1, 0.0, 1.0, 0.3]), (200, 1))
    q_path[:, 3] = np.deg2rad(np.linspace(150, 210, 200))
    path = robot.follow(robot.fk(q_path), q_start=q_path[0])
    assert np.abs(np.diff(path.q, axis=0)).max() < np.deg2rad(1)
    np.testing.assert_allclose(path.q, q_path, atol=1e-9)
    assert np.rad2deg(path.q[-1, 3]) == pytest.approx(210)


def test_manipulability_picks_the_start_branch_by_eq_9() -> None:
    """`manipulability` starts on the branch of largest sqrt(det(J J^T)), then follows by eq. 6."""
    robot = KR5()
    start = pose_from_vector([0.8, -0.4, 1, 0, 0, np.pi])
    end = pose_from_vector([0.6, 0.4, 1, 0, 0, np.pi])
    poses = np.stack(
        [make_pose(start[:3, 3] * (1 - s) + end[:3, 3] * s, start[:3, :3]) for s in np.linspace(0, 1, 50)]
    )
    res = robot.ik(poses[0])
    manip = robot.manipulability(np.where(res.within_limits[:, None], res.q, 0.0))
    manip[~res.within_limits] = -1
    for criterion in CRITERIA:
        path = robot.follow(poses, criterion=criterion)
        assert not path.branch_change.any()
        if criterion == "manipulability":
            assert path.slot[0] == int(np.argmax(manip))


def test_unreachable_sample_names_its_index() -> None:
    """A path leaving the reachable shell stops with an error naming the first bad sample."""
    robot = KR5()
    xs = np.linspace(0.8, 1.6, 20)
    poses = np.stack([pose_from_vector([x, 0, 1.0, 0, 0, np.pi]) for x in xs])
    with pytest.raises(
        UnreachableError, match=r"path sample 1[0-9] \(position \(1\.[0-9]+, 0\.0+, 1\.0+\) m\) is unreachable: outside the reachable shell"
    ) as err:
        robot.follow(poses)
    k = err.value.index
    assert k is not None and robot.ik(poses[k - 1]).reachable and not robot.ik(poses[k]).reachable


def test_first3_tie_between_wrist_branches_goes_to_the_nearer_one() -> None:
    """first3 ignores joints 4-6; starting on a flip branch keeps the flip branch."""
    robot = KR5()
    q_flip = np.array([0.2, 1.3, 0.1, 0.5 + np.pi, -0.8, 0.3 + np.pi])
    path = robot.follow(robot.fk(q_flip)[None], q_start=q_flip, criterion="first3")
    np.testing.assert_allclose(path.q[0], q_flip, atol=1e-9)
    assert path.slot[0] % 2 == 1  # a flip slot


def test_q_ref_that_does_not_broadcast_is_refused() -> None:
    """A q_ref batch that does not match the poses raises InputError, one that does broadcasts."""
    robot = KR5()
    with pytest.raises(InputError, match="does not broadcast"):
        robot.ik(np.stack([np.eye(4)] * 3), q_ref=np.zeros((2, 6)))
    assert robot.ik(robot.fk(robot.home), q_ref=np.zeros((2, 6))).q.shape == (2, 8, 6)
