"""How well the MJCF's collision geoms (class "collision": boxes, cylinders, capsules) cover the arm's
visual geometry (class "visual": boxes and cylinders), and what the collision check costs.

Run:  .venv/bin/python benchmarks/collision_coverage.py [--configs 20000] [--seed 0] [--points 4000] [--smoke]
(--smoke: --configs 40 --points 200: 200 surface and 20,000 volume points per link)

A collision checker must be conservative: each link's collision geoms must hold its visual geoms.
Per link, in the link's own frame (a link is rigid: its own collision geoms cover its own visual
geometry the same way in every configuration):
  skin     share of points sampled uniformly on the visual geoms' surfaces inside the link's own
           collision geom(s) (a convex collision geom holding a convex geom's surface holds its volume)
  volume   share of the visual geoms' volume inside them (Monte Carlo)
  worst    the largest signed distance of a surface point to the link's collision geoms [mm]:
           > 0 how far outside the worst uncovered point is, <= 0 every point is inside, at least
           this deep (the shapes' margin over the visual geoms)
  any      share of surface points inside any link's collision geom, over the random configurations
           (a neighbour's collision geom may cover what a link's own misses)
  ratio    collision volume / visual volume (both unions, Monte Carlo): how conservative
  empty    share of the collision volume holding no visual geometry
  total    the same over the whole arm (volumes summed over the links)
Then, on random configurations inside the joint limits (seeded), the collision-geom check
(CollisionChecker) against the same check on the visual geoms (mj_geomDistance between every visual
geom of the same body pairs, and the floor), per body pair: how often they disagree. "visual only"
(the visual geometry collides, the checker misses it) must be 0 for a conservative checker; "collision
only" is the checker's false alarms, the price of its margin. Then the checker's clearance at the
`home` keyframe and along the paper's line and circle (analytic planner, 100 steps), and last its
cost per sample.
"""

import argparse
import time

import _common
import mujoco
import numpy as np

from kr5sim import KR5, plan, sample
from kr5sim.geometry import make_pose
from kr5sim.planning import paper_circle, paper_line
from kr5sim.sim.collisions import CollisionChecker, Obstacle, checked_pairs, collision_scene

_G = mujoco.mjtGeom
BOX, CYLINDER, CAPSULE, SPHERE = (
    int(t) for t in (_G.mjGEOM_BOX, _G.mjGEOM_CYLINDER, _G.mjGEOM_CAPSULE, _G.mjGEOM_SPHERE)
)
HOME = np.deg2rad([0.0, 90.0, 0.0, 0.0, 0.0, 0.0])
SURFACE_POINTS = 4000  # per link (--points)
ON = 1e-9  # [m] a point this close to a collision geom's surface is on it (covered)
VOLUME_SHARE = 100  # volume points per surface point: 400,000 per link, in the box around its geoms


def local_frame(model, g):
    """A geom's pose in its body's frame (4, 4)."""
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[g])
    return make_pose(model.geom_pos[g], rot.reshape(3, 3))


def surface_points(kind, size, n, rng):
    """n points uniform on a box's (half sizes) or a cylinder's (radius, half height) surface."""
    if kind == BOX:
        areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]] * 2)
        face = rng.choice(6, n, p=areas / areas.sum())
        pts = rng.uniform(-1, 1, (n, 3)) * size
        axis = face % 3
        pts[np.arange(n), axis] = np.where(face < 3, 1, -1) * size[axis]
        return pts
    r, h = size[0], size[1]
    side, cap = 2 * np.pi * r * 2 * h, np.pi * r**2
    on_side = rng.random(n) < side / (side + 2 * cap)
    phi = rng.uniform(0, 2 * np.pi, n)
    rad = np.where(on_side, r, r * np.sqrt(rng.random(n)))
    z = np.where(on_side, rng.uniform(-h, h, n), np.where(rng.random(n) < 0.5, h, -h))
    return np.column_stack([rad * np.cos(phi), rad * np.sin(phi), z])


def area(kind, size):
    if kind == BOX:
        return 8 * (size[0] * size[1] + size[1] * size[2] + size[0] * size[2])
    return 2 * np.pi * size[0] * (2 * size[1] + size[0])


def signed_distance(kind, size, pts):
    """Signed distance [m] of points (n, 3) in a geom's frame to a box, cylinder, capsule or sphere."""
    if kind == SPHERE:
        return np.linalg.norm(pts, axis=1) - size[0]
    if kind == CAPSULE:
        axis = np.clip(pts[:, 2], -size[1], size[1])
        return np.linalg.norm(pts - np.column_stack([0 * axis, 0 * axis, axis]), axis=1) - size[0]
    if kind == CYLINDER:
        q = np.column_stack([np.hypot(pts[:, 0], pts[:, 1]) - size[0], np.abs(pts[:, 2]) - size[1]])
    else:
        q = np.abs(pts) - size[:3]
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def in_frame(frame, pts):
    """Points (n, 3) given in a frame's parent, expressed in the frame."""
    return (pts - frame[:3, 3]) @ frame[:3, :3]


def link_geoms(model):
    """{body name: (visual geoms, collision geoms)} for the arm's bodies."""
    out = {}
    for b in range(1, model.nbody):
        geoms = np.flatnonzero(model.geom_bodyid == b)
        visual = [g for g in geoms if model.geom_group[g] == 2 and model.geom_type[g] in (BOX, CYLINDER)]
        collision = [g for g in geoms if model.geom_contype[g] or model.geom_conaffinity[g]]
        out[model.body(b).name] = (visual, collision)
    return out


def union_distance(model, geoms, pts):
    """Smallest signed distance of body-frame points to any of the geoms [m]."""
    return np.min(
        [
            signed_distance(model.geom_type[g], model.geom_size[g], in_frame(local_frame(model, g), pts))
            for g in geoms
        ],
        axis=0,
    )


def link_coverage(model, visual, collision, rng, points=SURFACE_POINTS):
    """skin and volume coverage, worst signed distance [m], collision and visual volumes [m^3], empty
    share; skin points (`points` on the surface, VOLUME_SHARE times as many in the volume)."""
    areas = np.array([area(model.geom_type[g], model.geom_size[g]) for g in visual])
    counts = rng.multinomial(points, areas / areas.sum())
    skin = np.vstack(
        [
            surface_points(model.geom_type[g], model.geom_size[g], k, rng) @ local_frame(model, g)[:3, :3].T
            + local_frame(model, g)[:3, 3]
            for g, k in zip(visual, counts, strict=True)
        ]
    )
    outside = union_distance(model, collision, skin)
    corners = np.vstack([local_frame(model, g)[:3, 3] for g in (*visual, *collision)])
    reach = max(float(np.linalg.norm(model.geom_size[g])) + 0.01 for g in (*visual, *collision))
    lo, hi = corners.min(axis=0) - reach, corners.max(axis=0) + reach
    pts = rng.uniform(lo, hi, (VOLUME_SHARE * points, 3))
    in_vis, in_col = union_distance(model, visual, pts) <= 0, union_distance(model, collision, pts) <= 0
    box = float(np.prod(hi - lo))
    vis_vol, col_vol = in_vis.mean() * box, in_col.mean() * box
    return (
        float((outside <= ON).mean()),
        float((in_vis & in_col).sum() / in_vis.sum()),
        float(outside.max()),
        col_vol,
        vis_vol,
        float((in_col & ~in_vis).sum() / in_col.sum()),
        skin,
    )


def covered_by_any(model, body, skin, qs):
    """Share of a link's skin points inside any collision geom of the arm, over configurations qs."""
    data = mujoco.MjData(model)
    collision = [g for g in range(model.ngeom) if model.geom_bodyid[g] and model.geom_contype[g]]
    shares = []
    for q in qs:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        world = skin @ data.xmat[body].reshape(3, 3).T + data.xpos[body]
        dist = np.min(
            [
                signed_distance(
                    model.geom_type[g],
                    model.geom_size[g],
                    (world - data.geom_xpos[g]) @ data.geom_xmat[g].reshape(3, 3),
                )
                for g in collision
            ],
            axis=0,
        )
        shares.append((dist <= ON).mean())
    return float(np.mean(shares))


def body_pairs(model, names):
    """The checked geom pairs grouped by body pair: {"link3/link1": (column indices, visual geom pairs)}
    (the floor stands for itself on the visual side)."""
    groups = link_geoms(model)
    by_body = {model.body(name).id: vis for name, (vis, _) in groups.items()}
    out = {}
    for j, (g1, g2) in enumerate(checked_pairs(model)):
        b1, b2 = model.geom_bodyid[g1], model.geom_bodyid[g2]
        side2 = [g2] if b2 == 0 else by_body[b2]
        cols, _ = out.setdefault(names[j], ([], [(a, b) for a in by_body[b1] for b in side2]))
        cols.append(j)
    return out


def disagreement(model, qs):
    """Per checked body pair: (configurations) collision geoms collide, visual geoms collide."""
    checker = CollisionChecker()
    hit = checker.check(qs).distances < 0
    pairs = body_pairs(model, checker.pairs)
    data = mujoco.MjData(model)
    caps = np.column_stack([hit[:, cols].any(axis=1) for cols, _ in pairs.values()])
    vis = np.zeros_like(caps)
    for k, q in enumerate(qs):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for j, (_, group) in enumerate(pairs.values()):
            vis[k, j] = any(mujoco.mj_geomDistance(model, data, a, b, 0.05, None) < 0 for a, b in group)
    return list(pairs), caps, vis


def clearances(shown=4):
    """The checker's clearance [m] at home and along the paper's line and circle (analytic planner,
    100 steps, distances up to 2 m): per case (name, samples, [(body pair, its smallest distance over
    the samples)] for the `shown` closest body pairs and the closest floor pair of the forearm and
    wrist (links 3-6): link1's and link2's axis-2 housings keep fixed heights)."""
    checker = CollisionChecker(distmax=2.0)
    robot = KR5()
    names = np.array(checker.pairs)
    cases = [("home", HOME[None])]
    cases += [
        (f.__name__, plan(robot, sample(f(), steps=100), "analytic").q) for f in (paper_line, paper_circle)
    ]
    rows = []
    for name, q in cases:
        least = checker.check(q).distances.min(axis=0)
        by_pair = {n: float(least[names == n].min()) for n in dict.fromkeys(checker.pairs)}
        ranked = sorted(by_pair.items(), key=lambda item: item[1])
        floor = next(item for item in ranked if item[0].endswith("/floor") and item[0][4] in "3456")
        rows.append((name, len(q), [*ranked[:shown], *([floor] if floor not in ranked[:shown] else [])]))
    return rows


def cost(qs):
    """Seconds per sample of CollisionChecker.check with no obstacle and with three, by batch size."""
    obstacles = (
        Obstacle("table", "box", (0.4, 0.3, 0.02), make_pose([0.9, 0.0, 0.4], np.eye(3))),
        Obstacle("post", "cylinder", (0.08, 0.6), make_pose([0.3, 0.8, 0.6], np.eye(3))),
        Obstacle("ball", "sphere", (0.1,), make_pose([0.6, -0.6, 1.0], np.eye(3))),
    )
    rows = []
    for obs in ((), obstacles):
        checker = CollisionChecker(obstacles=obs)
        for batch in (qs[:100], qs[:2000]):
            start = time.perf_counter()
            for _ in range(5):
                checker.check(batch)
            rows.append(
                (len(obs), len(checker.pairs), len(batch), (time.perf_counter() - start) / (5 * len(batch)))
            )
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=20000, help="random configurations")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--points", type=int, default=SURFACE_POINTS, help="surface points per link")
    args = _common.parse(parser, configs=40, points=200)
    rng = np.random.default_rng(args.seed)
    model = collision_scene(None)
    qs = rng.uniform(model.jnt_range[:, 0], model.jnt_range[:, 1], (args.configs, 6))

    print(f"{'link':6} {'skin':>7} {'volume':>7} {'worst mm':>9} {'any':>7} {'ratio':>6} {'empty':>6}")
    col_total = vis_total = empty_total = 0.0
    for name, (visual, collision) in link_geoms(model).items():
        skin_share, vol_share, worst, col_vol, vis_vol, empty, skin = link_coverage(
            model, visual, collision, rng, args.points
        )
        anyone = covered_by_any(model, model.body(name).id, skin, qs[:200])
        ratio = col_vol / vis_vol
        row = f"{skin_share:7.1%} {vol_share:7.1%} {1e3 * worst:9.1f} {anyone:7.1%} {ratio:6.2f} {empty:6.1%}"
        print(f"{name:6} {row} ({len(collision)} collision geoms)")
        col_total, vis_total, empty_total = (
            col_total + col_vol,
            vis_total + vis_vol,
            empty_total + empty * col_vol,
        )
    print(
        f"{'total':6} {'':7} {'':7} {'':9} {'':7} {col_total / vis_total:6.2f} {empty_total / col_total:6.1%}"
    )

    start = time.perf_counter()
    names, caps, vis = disagreement(model, qs)
    took = time.perf_counter() - start
    print(f"\n{args.configs} random configurations ({took:.1f} s): collision vs visual geoms, per body pair")
    print(f"{'pair':14} {'both':>6} {'collision only':>15} {'visual only':>12}")
    for j, name in enumerate(names):
        both, c_only, v_only = (
            (caps[:, j] & vis[:, j]).sum(),
            (caps[:, j] & ~vis[:, j]).sum(),
            (~caps[:, j] & vis[:, j]).sum(),
        )
        if both or c_only or v_only:
            print(f"{name:14} {both:6d} {c_only:15d} {v_only:12d}")
    floor = np.array(["floor" in n for n in names])
    for what, cols in (("self", ~floor), ("floor", floor), ("all", np.ones_like(floor))):
        c, v = caps[:, cols].any(axis=1), vis[:, cols].any(axis=1)
        print(
            f"{what:5}: collision geoms collide {c.mean():6.2%}, visual {v.mean():6.2%},"
            f" disagree {(c != v).mean():6.2%} (collision only {(c & ~v).mean():.2%},"
            f" visual only {(~c & v).mean():.2%}; false alarms {(c & ~v).sum() / max(c.sum(), 1):.1%}"
            " of the flagged)"
        )

    print("\nclearance of the collision geoms [mm]: the closest body pairs (minimum over the samples)")
    for name, n, closest in clearances():
        print(f"{name:13} {n:4d} samples: " + ", ".join(f"{pair} {1e3 * d:.1f}" for pair, d in closest))

    print("\ncost of CollisionChecker.check (mj_kinematics + mj_geomDistance per pair, one thread)")
    for n_obs, n_pairs, n, per in cost(qs):
        print(f"  {n_obs} obstacles, {n_pairs} pairs, {n:5d} samples: {1e6 * per:6.1f} us per sample")


if __name__ == "__main__":
    main()
