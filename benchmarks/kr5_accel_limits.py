"""The PTP acceleration and jerk limits of `kr5sim.planning.ptp`, derived from the MJCF with MuJoCo.

Run:  .venv/bin/python benchmarks/kr5_accel_limits.py [--safety 0.5] [--ramp 0.05] [--samples 5000] [--smoke]
(--smoke: --samples 20)

The KR5's design data has no axis accelerations, so each joint's is derived from its drive:

    a_i = SAFETY (tau_i - |g_i(home)|) / M_ii(home),    j_i = a_i / RAMP

tau_i the joint's drive limit (its `actuatorfrcrange` [N m]: the servo and the gravity compensation
routed through the actuator share it), g(home) the gravity torque at the `home` keyframe (qfrc_bias
at rest), M_ii(home) the joint-space inertia's diagonal there (M e_i by mj_mulM, armature included). SAFETY
leaves the rest of the drive to the coupling of the axes, Coriolis terms, other poses and the servo's
feedback; RAMP is the time the jerk takes to build the acceleration up. `ptp.py`'s MAX_ACCEL is the
printed a rounded down to 3 significant figures, MAX_JERK that over RAMP.

The script also prints what the rule leaves out, for judging SAFETY: the torque all six axes need
accelerating at once at home, worst signs (|M| a + |g|), and the largest M_ii and |g_i| over random
configurations inside the joint limits (where the drives cannot give a_i alone).
"""

from __future__ import annotations

import argparse

import kr5sim  # noqa: F401  (first: it chooses MUJOCO_GL before anything imports mujoco)

# isort: split
import mujoco
import numpy as np

from kr5sim.kinematics import KR5, load_mjmodel

SAFETY = 0.5  # fraction of the drive's margin over gravity spent on one axis's acceleration
RAMP = 0.05  # [s] time for the jerk to build the full acceleration


def inertia_and_gravity(model: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint-space inertia M (6, 6) [kg m^2] (armature included) and gravity torque g (6,) [N m] at
    rest at q (6,) [rad]."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    for i in range(
        model.nv
    ):  # M e_i, column by column: mj_mulM's arguments are the same in every MuJoCo >= 3.3
        column = np.zeros(model.nv)
        mujoco.mj_mulM(model, data, column, np.eye(model.nv)[i])
        inertia[:, i] = column
    return inertia, data.qfrc_bias.copy()  # at rest the bias is gravity alone


def derive(safety: float = SAFETY, ramp: float = RAMP) -> dict[str, np.ndarray]:
    """The derivation's inputs and results at `home`: tau, g, M_ii [SI], accel (6,) [rad/s^2],
    jerk (6,) [rad/s^3], and the inertia matrix M (6, 6)."""
    model = load_mjmodel()
    home = model.key("home").qpos.copy()
    inertia, gravity = inertia_and_gravity(model, home)
    tau = model.jnt_actfrcrange[:, 1].copy()
    if not np.allclose(model.actuator_forcerange[:, 1], tau):
        raise SystemExit("the servos' forcerange differs from the joints' actuatorfrcrange")
    accel = safety * (tau - np.abs(gravity)) / np.diag(inertia)
    return {
        "tau": tau,
        "gravity": gravity,
        "m_ii": np.diag(inertia).copy(),
        "armature": model.dof_armature.copy(),
        "accel": accel,
        "jerk": accel / ramp,
        "inertia": inertia,
        "home": home,
    }


def round_down(x: np.ndarray, digits: int = 3) -> np.ndarray:
    """x rounded down (towards zero) to `digits` significant figures."""
    scale = 10.0 ** (digits - 1 - np.floor(np.log10(np.abs(x))))
    return np.floor(x * scale) / scale


def worst_over_workspace(samples: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The largest M_ii [kg m^2] and |g_i| [N m] over random configurations inside the joint limits."""
    model, robot = load_mjmodel(), KR5()
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    qs = np.random.default_rng(seed).uniform(lo, hi, (samples, 6))
    m_max, g_max = np.zeros(6), np.zeros(6)
    for q in qs:
        inertia, gravity = inertia_and_gravity(model, q)
        m_max = np.maximum(m_max, np.diag(inertia))
        g_max = np.maximum(g_max, np.abs(gravity))
    return m_max, g_max


def main() -> None:
    import _common  # here: tests/test_ptp.py loads this file without benchmarks/ on sys.path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--safety", type=float, default=SAFETY)
    parser.add_argument("--ramp", type=float, default=RAMP, help="jerk ramp time [s]")
    parser.add_argument("--samples", type=int, default=5000, help="random poses for the worst case")
    args = _common.parse(parser, samples=20)
    d = derive(args.safety, args.ramp)
    speed = KR5().max_speed
    print(f"a_i = {args.safety:g} (tau_i - |g_i|) / M_ii at home, j_i = a_i / {args.ramp:g} s\n")
    print("| axis | tau [N m] | |g| [N m] | M_ii (armature) [kg m^2] | a [rad/s^2] | j [rad/s^3] | v/a [s] |")
    print("|---|---|---|---|---|---|---|")
    for i in range(6):
        print(
            f"| A{i + 1} | {d['tau'][i]:g} | {abs(d['gravity'][i]):.3f} | {d['m_ii'][i]:.4f} "
            f"({d['armature'][i]:g}) | {d['accel'][i]:.4f} | {d['jerk'][i]:.2f} "
            f"| {speed[i] / d['accel'][i]:.3f} |"
        )
    rounded = round_down(d["accel"])
    print(f"\nMAX_ACCEL = {rounded.tolist()}  # rad/s^2, rounded down to 3 significant figures")
    print(f"MAX_JERK = MAX_ACCEL / {args.ramp:g} = {np.round(rounded / args.ramp, 6).tolist()}  # rad/s^3")
    coupled = np.abs(d["inertia"]) @ d["accel"] + np.abs(d["gravity"])
    print(
        "\nall axes at a at once, worst signs, at home: (|M| a + |g|) / tau =",
        np.round(coupled / d["tau"], 3),
    )
    m_max, g_max = worst_over_workspace(args.samples)
    alone = (d["tau"] - g_max) / m_max
    print(
        f"over {args.samples} random poses: max M_ii =",
        np.round(m_max, 4),
        ", max |g_i| =",
        np.round(g_max, 3),
    )
    print(
        "  one axis alone at its worst M_ii and |g_i|: (tau - |g|max) / M_ii,max / a =",
        np.round(alone / d["accel"], 3),
    )


if __name__ == "__main__":
    main()
