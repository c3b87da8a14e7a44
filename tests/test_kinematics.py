"""KR5.fk and KR5.jacobian against MuJoCo's own kinematics and finite differences."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import random_q

from kr5sim import KR5, InputError, load_mjmodel, rotation_angle


def mujoco_site_pose(robot: KR5, q: np.ndarray, site: str = "ee") -> tuple[np.ndarray, np.ndarray]:
    """Site positions (n, 3) and rotations (n, 3, 3) by mj_kinematics, for each row of q."""
    model = load_mjmodel(tool_offset=robot.tool_offset)
    data = mujoco.MjData(model)
    pos, rot = np.empty((len(q), 3)), np.empty((len(q), 3, 3))
    for k, qk in enumerate(q):
        data.qpos[:] = qk
        mujoco.mj_kinematics(model, data)
        pos[k] = data.site(site).xpos
        rot[k] = data.site(site).xmat.reshape(3, 3)
    return pos, rot


def test_fk_equals_mujoco_site(robot: KR5) -> None:
    """For 1000 random q in limits, fk equals MuJoCo's ee site to 1e-10 m and 1e-10 rad."""
    q = random_q(robot, 1000, seed=1)
    pos, rot = mujoco_site_pose(robot, q)
    pose = robot.fk(q)
    assert np.abs(pose[:, :3, 3] - pos).max() < 1e-10
    assert rotation_angle(pose[:, :3, :3], rot).max() < 1e-10


def test_wrist_center_equals_mujoco_site(robot: KR5) -> None:
    """The wrist centre frame equals MuJoCo's wrist_center site."""
    q = random_q(robot, 200, seed=2)
    pos, _ = mujoco_site_pose(robot, q, site="wrist_center")
    assert np.abs(robot.wrist_center(q) - pos).max() < 1e-10


def test_jacobian_equals_mj_jac_site(robot: KR5) -> None:
    """jacobian equals mj_jacSite with its [linear; angular] blocks swapped to [angular; linear]."""
    model = load_mjmodel(tool_offset=robot.tool_offset)
    data = mujoco.MjData(model)
    jacp, jacr = np.zeros((3, 6)), np.zeros((3, 6))
    q = random_q(robot, 200, seed=3)
    jac = robot.jacobian(q)
    for k, qk in enumerate(q):
        data.qpos[:] = qk
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, model.site("ee").id)
        np.testing.assert_allclose(jac[k], np.vstack([jacr, jacp]), atol=1e-10)


def test_jacobian_equals_central_differences(robot: KR5) -> None:
    """Linear rows match d(position)/dq and angular rows match the rotation's derivative."""
    q = random_q(robot, 50, seed=4)
    h = 1e-6
    jac = robot.jacobian(q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        plus, minus = robot.fk(q + dq), robot.fk(q - dq)
        lin = (plus[:, :3, 3] - minus[:, :3, 3]) / (2 * h)
        # omega^ = dR/dq R^T; take the vee of its skew part
        dr = (plus[:, :3, :3] - minus[:, :3, :3]) / (2 * h)
        w = dr @ np.swapaxes(robot.fk(q)[:, :3, :3], 1, 2)
        ang = np.stack([w[:, 2, 1] - w[:, 1, 2], w[:, 0, 2] - w[:, 2, 0], w[:, 1, 0] - w[:, 0, 1]], 1) / 2
        np.testing.assert_allclose(jac[:, 3:, i], lin, atol=1e-8)
        np.testing.assert_allclose(jac[:, :3, i], ang, atol=1e-8)


def test_batching_over_leading_axes(robot: KR5) -> None:
    """fk, jacobian and manipulability accept (..., 6) and agree with the unbatched calls."""
    q = random_q(robot, 12, seed=5).reshape(3, 4, 6)
    assert robot.fk(q).shape == (3, 4, 4, 4)
    assert robot.frames(q).shape == (3, 4, 7, 4, 4)
    assert robot.jacobian(q).shape == (3, 4, 6, 6)
    assert robot.manipulability(q).shape == (3, 4)
    np.testing.assert_allclose(robot.fk(q)[1, 2], robot.fk(q[1, 2]), atol=0)


def test_manipulability_is_sqrt_det_jjt_and_zero_at_wrist_singularity(robot: KR5) -> None:
    """manipulability equals sqrt(det(J J^T)) (eq. 9) and vanishes when theta5 = 0."""
    q = random_q(robot, 100, seed=6)
    jac = robot.jacobian(q)
    direct = np.sqrt(np.linalg.det(jac @ np.swapaxes(jac, 1, 2)))
    np.testing.assert_allclose(robot.manipulability(q), direct, rtol=1e-8)
    q[:, 4] = 0.0
    assert robot.manipulability(q).max() < 1e-12


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((2, 7)), [0, 0, 0, 0, 0, np.nan], [np.inf] * 6])
def test_bad_joint_vectors_are_refused(bad: object) -> None:
    """q of the wrong shape or with NaN/inf raises InputError with the reason."""
    with pytest.raises(InputError, match="q"):
        KR5().fk(bad)  # type: ignore[arg-type]
