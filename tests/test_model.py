"""The MJCF and what KR5 reads from it agree with the KR5 Arc's facts, typed in here on purpose (the DH
table, limits, speeds and estimated masses of models/README.md)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from kr5sim import KR5, ModelError, load_mjmodel, read_model_facts, robot_xml, scene_xml

# The KR5 Arc's table (models/README.md), typed here on purpose: an independent check of the MJCF.
DESIGN_A = [0.180, 0.600, 0.120, 0, 0, 0]
DESIGN_B = [0.400, 0, 0, 0.620, 0, 0]
DESIGN_ALPHA = np.pi / 2 * np.array([1, 0, 1, -1, 1, 0])
DESIGN_LIMITS_DEG = [(-155, 155), (-65, 180), (-68, 105), (-350, 350), (-130, 130), (-350, 350)]
DESIGN_SPEEDS_DEG_S = [154, 154, 228, 343, 384, 721]
DESIGN_MASSES = [38, 26, 20, 7, 3, 1]


def test_dh_table_matches_design_note() -> None:
    """The DH table read from the MJCF is the facts above.s table."""
    robot = KR5()
    np.testing.assert_allclose(robot.a, DESIGN_A, atol=1e-15)
    np.testing.assert_allclose(robot.b, DESIGN_B, atol=1e-15)
    np.testing.assert_allclose(robot.alpha, DESIGN_ALPHA, atol=1e-15)


def test_limits_speeds_masses_match_design_note_and_mjcf() -> None:
    """Limits, speeds and masses equal the facts above.and the compiled MJCF; masses sum to 127 kg."""
    robot = KR5()
    model = load_mjmodel(scene_xml())
    np.testing.assert_allclose(robot.joint_limits, np.deg2rad(DESIGN_LIMITS_DEG), atol=1e-12)
    np.testing.assert_array_equal(robot.joint_limits, model.jnt_range)
    assert not model.actuator_ctrllimited.any()  # feed-forward may lead a joint past its limit
    np.testing.assert_array_equal(model.jnt_actfrcrange[:, 1], [764, 764, 188, 31.4, 19.6, 11.8])
    np.testing.assert_allclose(robot.max_speed, np.deg2rad(DESIGN_SPEEDS_DEG_S), atol=1e-15)
    np.testing.assert_array_equal(robot.link_masses, DESIGN_MASSES)
    np.testing.assert_array_equal(robot.link_masses, model.body_mass[2:8])
    assert robot.base_mass + robot.link_masses.sum() == pytest.approx(127.0, abs=1e-12)
    assert model.body_mass.sum() == pytest.approx(127.0, abs=1e-12)


def test_home_keyframe_is_kuka_home_with_ctrl_equal_qpos() -> None:
    """The home keyframe is theta = (0, 90, 0, 0, 0, 0) deg and its ctrl equals its qpos."""
    model = load_mjmodel()
    key = model.key("home")
    np.testing.assert_allclose(key.qpos, np.deg2rad([0, 90, 0, 0, 0, 0]), atol=1e-15)
    np.testing.assert_array_equal(key.qpos, key.ctrl)


def test_wrist_centre_at_home() -> None:
    """At theta = (0, 90, 0, 0, 0, 0) deg the wrist centre is at (0.80, 0, 1.12) m."""
    q = np.deg2rad([0, 90, 0, 0, 0, 0])
    for tool in (0.0, 0.115):
        np.testing.assert_allclose(KR5(tool).wrist_center(q), [0.80, 0, 1.12], atol=1e-12)


def test_tool_offset_moves_ee_site() -> None:
    """load_mjmodel(tool_offset=...) moves the ee site along axis 6; bad offsets are refused."""
    model = load_mjmodel(tool_offset=0.115)
    assert model.site("ee").pos[2] == 0.115
    with pytest.raises(ValueError, match="tool offset"):
        KR5(tool_offset=-0.01)
    with pytest.raises(ValueError, match="tool offset"):
        KR5(tool_offset=float("nan"))


def test_model_not_in_dh_layout_is_refused(tmp_path) -> None:
    """An MJCF whose link bodies break the DH layout raises ModelError naming the body."""
    text = robot_xml().read_text().replace('pos="0.6 0 0"', 'pos="0.6 0.01 0"')
    bad = tmp_path / "bad.xml"
    bad.write_text(text)
    with pytest.raises(ModelError, match="link3"):
        read_model_facts(bad)


def test_scene_loads_without_warnings_and_has_camera_and_buffer() -> None:
    """scene.xml compiles, names its camera and has a 1920x1080 off-screen buffer."""
    model = load_mjmodel(scene_xml())
    assert model.camera("overview").id >= 0
    assert (model.vis.global_.offwidth, model.vis.global_.offheight) == (1920, 1080)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert all(w.number == 0 for w in data.warning)
