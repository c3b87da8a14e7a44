"""The scene simulates cleanly: random targets raise no warning, home is held still."""

from __future__ import annotations

import mujoco
import numpy as np

from kr5sim import load_mjmodel


def test_random_targets_step_two_seconds_without_warnings() -> None:
    """2 s under random targets within the joint ranges (new target every 0.2 s) gives no MuJoCo warning."""
    model = load_mjmodel()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(0)
    lo, hi = model.jnt_range.T
    steps = round(2.0 / model.opt.timestep)
    for k in range(steps):
        if k % round(0.2 / model.opt.timestep) == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.isfinite(data.qpos).all()


def test_home_keyframe_is_held_still() -> None:
    """At the home keyframe the servos hold the arm: drift < 1e-4 rad over 2 s."""
    model = load_mjmodel()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    start = data.qpos.copy()
    drift = 0.0
    for _ in range(round(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        drift = max(drift, float(np.abs(data.qpos - start).max()))
    assert drift < 1e-4
