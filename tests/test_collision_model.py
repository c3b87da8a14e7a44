"""The MJCF's collision geoms (class "collision") hold the arm's visual geometry: every point sampled on
and inside each link's visual boxes and cylinders (with their corners and rims) lies inside that
link's own collision geoms, in MuJoCo's geom frames at several configurations. A collision check on
these shapes is then conservative: where the visual geometry collides, so do they."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from kr5sim.sim.collisions import collision_scene

BOX, CYLINDER, CAPSULE, SPHERE = (
    int(t)
    for t in (
        mujoco.mjtGeom.mjGEOM_BOX,
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        mujoco.mjtGeom.mjGEOM_CAPSULE,
        mujoco.mjtGeom.mjGEOM_SPHERE,
    )
)
TOL = 1e-9  # [m]
POINTS = 600  # per visual geom, on its surface and as many inside
HOME = np.deg2rad([0.0, 90.0, 0.0, 0.0, 0.0, 0.0])
ADJACENT = [("base", "link1"), ("link1", "link2"), ("link2", "link3"), ("link3", "link4")]
ADJACENT += [("link4", "link5"), ("link5", "link6"), ("link4", "link6")]


def sample(kind: int, size: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Points (m, 3) in a box's (half sizes) or a cylinder's (radius, half length) frame: its corners or
    rims, n on its surface (faces or side and caps, by area) and n inside."""
    if kind == BOX:
        h = size[:3]
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
        face = rng.integers(0, 6, n)
        skin = rng.uniform(-1, 1, (n, 3)) * h
        skin[np.arange(n), face % 3] = np.where(face < 3, 1.0, -1.0) * h[face % 3]
        inside = rng.uniform(-1, 1, (n, 3)) * h
        return np.vstack([corners, skin, inside])
    assert kind == CYLINDER, kind
    r, h = size[0], size[1]
    phi = rng.uniform(0, 2 * np.pi, (3, n))
    rims = np.column_stack([r * np.cos(phi[0]), r * np.sin(phi[0]), np.where(phi[0] < np.pi, h, -h)])
    side = np.column_stack([r * np.cos(phi[1]), r * np.sin(phi[1]), rng.uniform(-h, h, n)])
    rad = r * np.sqrt(rng.random(n))
    caps = np.column_stack([rad * np.cos(phi[2]), rad * np.sin(phi[2]), np.where(rng.random(n) < 0.5, h, -h)])
    inside = np.column_stack([rad * np.cos(phi[1]), rad * np.sin(phi[1]), rng.uniform(-h, h, n)])
    return np.vstack([rims, side, caps, inside])


def distance(kind: int, size: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distance [m] of points (n, 3) in a geom's frame to its box, cylinder, capsule or sphere."""
    if kind == SPHERE:
        return np.linalg.norm(p, axis=1) - size[0]
    if kind == CAPSULE:
        axis = np.zeros_like(p)
        axis[:, 2] = np.clip(p[:, 2], -size[1], size[1])
        return np.linalg.norm(p - axis, axis=1) - size[0]
    if kind == CYLINDER:
        q = np.column_stack([np.hypot(p[:, 0], p[:, 1]) - size[0], np.abs(p[:, 2]) - size[1]])
    else:
        assert kind == BOX, kind
        q = np.abs(p) - size[:3]
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def volume(kind: int, size: np.ndarray) -> float:
    r, h = size[0], size[1]
    return {
        BOX: 8 * float(np.prod(size[:3])),
        CYLINDER: 2 * np.pi * r**2 * h,
        CAPSULE: 2 * np.pi * r**2 * h + 4 / 3 * np.pi * r**3,
        SPHERE: 4 / 3 * np.pi * r**3,
    }[kind]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return collision_scene(None)


def geoms(model: mujoco.MjModel, body: int) -> tuple[list[int], list[int]]:
    """A body's visual geoms (group 2, no contacts) and collision geoms (class "collision")."""
    own = [int(g) for g in np.flatnonzero(model.geom_bodyid == body)]
    visual = [g for g in own if model.geom_group[g] == 2 and not model.geom_contype[g]]
    collision = [g for g in own if model.geom_contype[g] or model.geom_conaffinity[g]]
    return visual, collision


def test_collision_geoms_keep_their_class(model: mujoco.MjModel) -> None:
    for body in range(1, model.nbody):
        visual, collision = geoms(model, body)
        assert visual and collision, model.body(body).name
        assert all(model.geom_type[g] in (BOX, CYLINDER) for g in visual)
        assert all(model.geom_conaffinity[g] == 0 for g in visual)
        for g in collision:
            assert (model.geom_contype[g], model.geom_conaffinity[g], model.geom_group[g]) == (1, 1, 3)
    excluded = {int(s) for s in model.exclude_signature}
    for a, b in ADJACENT:
        b1, b2 = sorted((model.body(a).id, model.body(b).id))
        assert (b1 << 16) + b2 in excluded, (a, b)
    assert len(excluded) == len(ADJACENT)


def test_every_visual_point_is_inside_its_links_collision_geoms(model: mujoco.MjModel) -> None:
    rng = np.random.default_rng(7)
    qs = np.vstack([HOME, rng.uniform(model.jnt_range[:, 0], model.jnt_range[:, 1], (3, 6))])
    data = mujoco.MjData(model)
    local = {
        g: sample(int(model.geom_type[g]), model.geom_size[g], POINTS, rng)
        for body in range(1, model.nbody)
        for g in geoms(model, body)[0]
    }
    for q in qs:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for body in range(1, model.nbody):
            visual, collision = geoms(model, body)
            for g in visual:
                world = local[g] @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
                inside = np.min(
                    [
                        distance(
                            int(model.geom_type[c]),
                            model.geom_size[c],
                            (world - data.geom_xpos[c]) @ data.geom_xmat[c].reshape(3, 3),
                        )
                        for c in collision
                    ],
                    axis=0,
                )
                worst = int(inside.argmax())
                assert inside[worst] <= TOL, (
                    f"{model.body(body).name}: visual geom {g} has a point {1e3 * inside[worst]:.2f} mm"
                    f" outside its collision geoms at q = {np.round(q, 3).tolist()}"
                )


def test_the_collision_geoms_stay_tight(model: mujoco.MjModel) -> None:
    """Summed geom volumes (overlaps counted twice on both sides): the collision shapes of the arm are
    within 1.5x of its visual geoms', no link's beyond 2x."""
    totals = np.zeros(2)
    for body in range(1, model.nbody):
        vis, col = (
            sum(volume(int(model.geom_type[g]), model.geom_size[g]) for g in side)
            for side in geoms(model, body)
        )
        assert col < 2 * vis, model.body(body).name
        totals += col, vis
    assert totals[0] < 1.5 * totals[1]
