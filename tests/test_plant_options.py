"""The plant that is not the model: validated options, friction on the true model only, seeded mass
errors on the controller's model only, seeded quantised noisy measurements, presets and TOML files."""

from __future__ import annotations

import dataclasses
import json
import math

import mujoco
import numpy as np
import pytest

from kr5sim import InputError
from kr5sim.kinematics import load_mjmodel, read_model_facts
from kr5sim.sim.plant_options import ARM_JOINTS, PER_JOINT, PlantOptions, arm_bodies, arm_dofs
from kr5sim.sim.plant_presets import PRESETS, SOURCES, load_plant

REALISTIC = PRESETS["realistic"]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_mjmodel()


def test_defaults_are_the_ideal_plant_and_scalars_broadcast() -> None:
    """The defaults are ideal; one number stands for all six joints; any one change is not ideal."""
    ideal = PlantOptions()
    assert ideal.ideal and ideal == PRESETS["ideal"] and ideal.coulomb_nm == (0.0,) * 6
    assert PlantOptions(coulomb_nm=2).coulomb_nm == (2.0,) * 6
    assert PlantOptions(viscous_nm_s_rad=np.arange(6.0)).viscous_nm_s_rad == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    assert PlantOptions(name="x", seed=7).ideal  # neither changes the plant
    for change in (
        {"coulomb_nm": [0, 0, 0, 0, 0, 1e-9]},
        {"encoder_resolution_rad": 1e-6},
        {"velocity_noise_rad_s": 1e-3},
        {"measurement_delay_steps": 1},
        {"command_delay_steps": 1},
        {"mass_error": 0.01},
        {"servo": "cascade"},
    ):
        assert not PlantOptions(**change).ideal, change
    assert not REALISTIC.ideal


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("coulomb_nm", -1.0),
        ("coulomb_nm", [1, 2, 3]),
        ("viscous_nm_s_rad", [0, 0, 0, 0, 0, math.nan]),
        ("encoder_resolution_rad", math.inf),
        ("encoder_noise_rad", "0.1"),
        ("velocity_noise_rad_s", [0, 0, 0, 0, 0, -1e-3]),
        ("velocity_noise_rad_s", True),
        ("encoder_noise_rad", [[0.0] * 6]),
        ("measurement_delay_steps", -1),
        ("measurement_delay_steps", 1001),
        ("command_delay_steps", 1.0),
        ("command_delay_steps", True),
        ("mass_error", 0.5),
        ("mass_error", -0.01),
        ("mass_error", math.nan),
        ("seed", -1),
        ("seed", 1.5),
        ("servo", 3),
        ("name", ""),
    ],
)
def test_each_bad_field_gives_an_input_error_naming_it(field: str, value: object) -> None:
    with pytest.raises(InputError) as caught:
        PlantOptions(**{field: value})  # type: ignore[arg-type]
    assert caught.value.arg == field


def test_the_limits_themselves_are_accepted() -> None:
    options = PlantOptions(measurement_delay_steps=1000, command_delay_steps=0, mass_error=0.499)
    assert options.measurement_delay_steps == 1000 and options.mass_error == 0.499


def test_arm_indices_are_the_six_hinges_of_links_1_to_6(model: mujoco.MjModel) -> None:
    assert arm_dofs(model).tolist() == list(range(6))
    assert [model.body(b).name for b in arm_bodies(model)] == [f"link{i}" for i in range(1, 7)]
    assert all(model.joint(n).type[0] == mujoco.mjtJoint.mjJNT_HINGE for n in ARM_JOINTS)


def test_apply_truth_copies_and_sets_friction_on_exactly_the_arm_dofs(model: mujoco.MjModel) -> None:
    frictionloss, damping = model.dof_frictionloss.copy(), model.dof_damping.copy()
    options = PlantOptions(coulomb_nm=[1, 2, 3, 4, 5, 6], viscous_nm_s_rad=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    truth = options.apply_truth(model)
    assert truth is not model
    np.testing.assert_array_equal(model.dof_frictionloss, frictionloss)  # the input is untouched
    np.testing.assert_array_equal(model.dof_damping, damping)
    dofs = arm_dofs(model)
    np.testing.assert_array_equal(truth.dof_frictionloss[dofs], [1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(truth.dof_damping[dofs], damping[dofs] + [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    rest = np.setdiff1d(np.arange(model.nv), dofs)
    np.testing.assert_array_equal(truth.dof_frictionloss[rest], frictionloss[rest])
    np.testing.assert_array_equal(truth.body_mass, model.body_mass)  # the truth keeps its masses
    assert PlantOptions(encoder_noise_rad=1e-6, mass_error=0.1).apply_truth(model) is model


def test_coulomb_friction_holds_a_joint_against_a_smaller_torque(model: mujoco.MjModel) -> None:
    """In the true model joint 6 stays put under 0.5x its Coulomb friction and turns under 2x it."""
    truth = PlantOptions(coulomb_nm=[0, 0, 0, 0, 0, 0.35]).apply_truth(model)
    truth.opt.gravity[:] = 0.0
    truth.actuator_gainprm[:, 0] = truth.actuator_biasprm[:, 1] = truth.actuator_biasprm[:, 2] = (
        0.0  # no servo
    )
    speeds = []
    for push in (0.5 * 0.35, 2.0 * 0.35):
        data = mujoco.MjData(truth)
        data.qfrc_applied[5] = push
        for _ in range(250):  # 0.5 s
            mujoco.mj_step(truth, data)
        speeds.append(abs(data.qvel[5]))
    assert speeds[0] < 0.05 * speeds[1]  # without friction: 0.5


def test_apply_belief_scales_link_masses_by_exactly_the_factors(model: mujoco.MjModel) -> None:
    mass, inertia = model.body_mass.copy(), model.body_inertia.copy()
    options = PlantOptions(mass_error=0.2, seed=3)
    belief = options.apply_belief(model)
    np.testing.assert_array_equal(model.body_mass, mass)  # the input is untouched
    np.testing.assert_array_equal(model.body_inertia, inertia)
    factors, bodies = options.mass_factors(), arm_bodies(model)
    np.testing.assert_allclose(belief.body_mass[bodies], mass[bodies] * factors, rtol=1e-15)
    np.testing.assert_allclose(belief.body_inertia[bodies], inertia[bodies] * factors[:, None], rtol=1e-15)
    others = np.setdiff1d(np.arange(model.nbody), bodies)
    np.testing.assert_array_equal(belief.body_mass[others], mass[others])
    assert belief.body_subtreemass[0] == pytest.approx(mass.sum() + (factors - 1) @ mass[bodies])  # setConst
    np.testing.assert_array_equal(belief.dof_armature, model.dof_armature)  # motors are not links
    assert PlantOptions(coulomb_nm=1.0).apply_belief(model) is model


def test_the_belief_changes_the_controllers_gravity_torques(model: mujoco.MjModel) -> None:
    """mj_inverse of the believed model holds the arm with other torques than the true one's."""
    belief = PlantOptions(mass_error=0.1).apply_belief(model)
    torques = []
    for m in (model, belief):
        data = mujoco.MjData(m)
        data.qpos[:] = [0.0, 1.2, 0.3, 0.0, 0.5, 0.0]
        mujoco.mj_inverse(m, data)
        torques.append(data.qfrc_inverse[1])
    assert abs(torques[1] / torques[0] - 1.0) > 1e-3


def test_mass_factors_are_seeded_bounded_and_scale_with_the_error() -> None:
    a, b = PlantOptions(mass_error=0.1, seed=5), PlantOptions(mass_error=0.1, seed=6)
    np.testing.assert_array_equal(a.mass_factors(), PlantOptions(mass_error=0.1, seed=5).mass_factors())
    assert not np.allclose(a.mass_factors(), b.mass_factors())
    assert a.mass_factors().shape == (6,) and np.all(np.abs(a.mass_factors() - 1.0) <= 0.1)
    doubled = PlantOptions(mass_error=0.2, seed=5).mass_factors()
    np.testing.assert_allclose(doubled - 1.0, 2.0 * (a.mass_factors() - 1.0))
    np.testing.assert_array_equal(PlantOptions().mass_factors(), np.ones(6))


def test_measure_is_seeded_and_draws_twelve_normals_per_state() -> None:
    q, qdot = np.linspace(-1.0, 1.0, 6), np.linspace(0.5, -0.5, 6)
    noisy = PlantOptions(encoder_noise_rad=1e-3, velocity_noise_rad_s=1e-2, seed=4)
    first = noisy.measure(q, qdot, noisy.measurement_rng())
    again = noisy.measure(q, qdot, noisy.measurement_rng())
    other = dataclasses.replace(noisy, seed=5)
    third = other.measure(q, qdot, other.measurement_rng())
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])
    assert not np.allclose(first[0], third[0]) and not np.allclose(first[1], third[1])
    z = np.random.default_rng([4, 2]).standard_normal(12)
    np.testing.assert_allclose(first[0], q + 1e-3 * z[:6])  # the documented order: q, then qdot
    np.testing.assert_allclose(first[1], qdot + 1e-2 * z[6:])
    rng = noisy.measurement_rng()
    singles = [noisy.measure(q, qdot, rng) for _ in range(3)]
    batch = noisy.measure(np.tile(q, (3, 1)), np.tile(qdot, (3, 1)), noisy.measurement_rng())
    np.testing.assert_array_equal(batch[0], [s[0] for s in singles])  # a batch draws as calls do
    quiet = PlantOptions(velocity_noise_rad_s=[0, 0, 0, 0, 0, 1e-2])
    rng = quiet.measurement_rng()
    quiet.measure(q, qdot, rng)  # draws 12 even with 11 sds zero
    assert rng.standard_normal() == np.random.default_rng([0, 2]).standard_normal(13)[12]
    exact = PlantOptions().measure(q, qdot, PlantOptions().measurement_rng())
    np.testing.assert_array_equal(exact[0], q)
    np.testing.assert_array_equal(exact[1], qdot)


def test_quantisation_rounds_to_the_nearest_multiple_per_joint() -> None:
    step = [1e-3, 0.0, 2e-3, 1e-5, 0.1, 0.0]
    options = PlantOptions(encoder_resolution_rad=step)
    q = np.array([0.01234, 0.01234, 0.0031, -0.123456789, 0.26, -0.3])
    q_meas, _ = options.measure(q, np.zeros(6), options.measurement_rng())
    np.testing.assert_allclose(q_meas, [0.012, 0.01234, 0.004, -0.12346, 0.3, -0.3], atol=1e-15)
    rng = np.random.default_rng(0)
    many = rng.uniform(-3.0, 3.0, (1000, 6))
    q_meas, _ = options.measure(many, np.zeros_like(many), options.measurement_rng())
    for j in (0, 2, 3, 4):
        counts = q_meas[:, j] / step[j]
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        assert np.all(np.abs(q_meas[:, j] - many[:, j]) <= step[j] / 2 + 1e-12)


def test_noise_has_the_requested_sd() -> None:
    sd_q, sd_v = np.array([1e-5, 0, 1e-4, 1e-3, 1e-2, 0.1]), np.array([0.1, 1e-2, 1e-3, 0, 1e-4, 1e-5])
    options = PlantOptions(encoder_noise_rad=sd_q, velocity_noise_rad_s=sd_v, seed=11)
    n = 20000
    q_meas, v_meas = options.measure(np.zeros((n, 6)), np.ones((n, 6)), options.measurement_rng())
    np.testing.assert_allclose(q_meas.std(axis=0), sd_q, rtol=0.03)  # sd of the sd: 0.5 %
    np.testing.assert_allclose((v_meas - 1.0).std(axis=0), sd_v, rtol=0.03)
    assert np.all(np.abs(q_meas.mean(axis=0)) <= 4 * sd_q / math.sqrt(n))


def test_measure_refuses_mismatched_shapes() -> None:
    with pytest.raises(InputError, match=r"\(\.\.\., 6\)"):
        PlantOptions().measure(np.zeros(5), np.zeros(5), PlantOptions().measurement_rng())
    with pytest.raises(InputError):
        PlantOptions().measure(np.zeros(6), np.zeros((2, 6)), PlantOptions().measurement_rng())


def test_summary_is_json_ready_with_the_name_first() -> None:
    summary = REALISTIC.summary()
    assert next(iter(summary)) == "name" and summary["name"] == "realistic"
    assert set(summary) == {f.name for f in dataclasses.fields(PlantOptions)}
    assert isinstance(summary["coulomb_nm"], list)
    assert json.loads(json.dumps(summary)) == summary
    assert PlantOptions(**{k: v for k, v in summary.items()}) == REALISTIC  # it round-trips


def test_presets_and_options_load_as_themselves() -> None:
    assert load_plant(None) is PRESETS["ideal"] and load_plant("ideal") is PRESETS["ideal"]
    assert load_plant("realistic") is REALISTIC
    custom = PlantOptions(coulomb_nm=1.0)
    assert load_plant(custom) is custom


def test_a_toml_file_overrides_its_base(tmp_path) -> None:  # type: ignore[no-untyped-def]
    file = tmp_path / "rough_arm.toml"
    file.write_text('base = "realistic"\nmass_error = 0.2\ncoulomb_nm = [1, 2, 3, 4, 5, 6]\nseed = 9\n')
    loaded = load_plant(file)
    assert loaded.name == "rough_arm" and loaded.mass_error == 0.2 and loaded.seed == 9
    assert loaded.coulomb_nm == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert loaded.viscous_nm_s_rad == REALISTIC.viscous_nm_s_rad and loaded.servo == "cascade"
    assert load_plant(str(file)) == loaded
    plain = tmp_path / "plain.toml"
    plain.write_text('name = "delayed"\nmeasurement_delay_steps = 3\nencoder_noise_rad = 1e-6\n')
    loaded = load_plant(plain)
    assert loaded == PlantOptions(name="delayed", measurement_delay_steps=3, encoder_noise_rad=1e-6)


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("coulumb_nm = 1.0\n", "coulumb_nm"),
        ("coulomb_nm = 'high'\n", "coulomb_nm"),
        ("coulomb_nm = [1, 2]\n", "coulomb_nm"),
        ("measurement_delay_steps = 1.5\n", "measurement_delay_steps"),
        ("mass_error = true\n", "mass_error"),
        ("servo = 1\n", "servo"),
        ("base = 'rough'\n", "base"),
        ("[coulomb_nm]\nj1 = 1.0\n", "coulomb_nm"),
        ("coulomb_nm = \n", "not valid TOML"),
    ],
)
def test_a_bad_toml_file_names_the_file_and_the_key(tmp_path, text: str, named: str) -> None:  # type: ignore[no-untyped-def]
    file = tmp_path / "bad.toml"
    file.write_text(text)
    with pytest.raises(InputError) as caught:
        load_plant(file)
    assert named in caught.value.message and str(file) in caught.value.message
    if named == "coulumb_nm":
        assert "known keys" in caught.value.message and "coulomb_nm" in caught.value.message


def test_missing_files_folders_and_unknown_names_are_refused(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match=r"no such file.*'ideal', 'realistic'"):
        load_plant(tmp_path / "missing.toml")
    with pytest.raises(InputError, match=r"not a preset nor a file.*'ideal', 'realistic'"):
        load_plant("rough")
    with pytest.raises(InputError, match="folder"):
        load_plant(tmp_path)
    with pytest.raises(InputError, match="PlantOptions"):
        load_plant(3)  # type: ignore[arg-type]


def test_sources_cover_every_assumption_of_the_realistic_preset() -> None:
    """Every field the realistic preset changes (but its name) has one short source line, no URL."""
    changed = {
        f.name for f in dataclasses.fields(PlantOptions) if getattr(REALISTIC, f.name) != f.default
    } - {"name"}
    assert changed <= set(SOURCES) and len(changed) >= 9
    for line in SOURCES.values():
        assert 20 < len(line) < 300 and "http" not in line


def test_realistic_numbers_follow_their_stated_rules(model: mujoco.MjModel) -> None:
    """Coulomb 3 % of the drive limit, viscous 2 % of it at the rated speed, a 2^14 x 100 count per
    turn, half a count of noise, speed noise of differencing over the MJCF's step."""
    limits = np.abs(model.jnt_actfrcrange).max(axis=1)
    speeds = read_model_facts().max_speed
    np.testing.assert_allclose(np.array(REALISTIC.coulomb_nm) / limits, 0.03, rtol=0.02)
    np.testing.assert_allclose(np.array(REALISTIC.viscous_nm_s_rad) * speeds / limits, 0.02, rtol=0.05)
    count = 2 * math.pi / (2**14 * 100)
    assert REALISTIC.encoder_resolution_rad == (count,) * 6
    assert REALISTIC.encoder_noise_rad == (count / 2,) * 6
    dt = model.opt.timestep
    assert dt == 0.002
    np.testing.assert_allclose(
        REALISTIC.velocity_noise_rad_s, math.sqrt(2 * (count**2 / 12 + count**2 / 4)) / dt
    )
    assert (REALISTIC.measurement_delay_steps, REALISTIC.command_delay_steps) == (1, 1)
    assert REALISTIC.mass_error == 0.1 and REALISTIC.servo == "cascade"
    assert set(PER_JOINT) < {f.name for f in dataclasses.fields(PlantOptions)}
