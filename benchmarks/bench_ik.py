"""Benchmark kr5sim's batched closed-form IK against py-opw-kinematics' `Robot.reach`.

Run:  .venv/bin/python benchmarks/bench_ik.py [--n 100000] [--seed 0] [--repeat 5] [--tool 0.0] [--smoke]
(needs the `bench` extra for py-opw-kinematics: pip install 'kr5sim[bench]'; without it, it says so in
one line and exits 2; --smoke: 1,000 poses, best of 1, the Table 4 job best of 10)

Both solvers get the same N random reachable poses (robot.fk of q drawn uniformly inside the joint
limits) in the same process, on one thread, and return all eight IK branches per pose. Timed (best
of --repeat, time.perf_counter): kr5sim ik.solve with check=False and check=True (FK residual of
every branch), and opw reach with and without joint limits. The scipy RigidTransform that reach
needs is built outside the timed region; kr5sim takes the (N, 4, 4) array as it is. Before timing
the script verifies that both solve the same problem (same FK, every branch reproduces the pose)
and exits with status 1 if not. A second section times the IK part of the paper's Table 4 job;
benchmarks/bench_planners.py times the whole job (IK and branch selection).
"""

import os

# one thread for numpy's BLAS, set before numpy is imported
os.environ.update(dict.fromkeys(("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import platform
import sys
import time
from importlib.metadata import version

import _common
import numpy as np
from opw_model import opw_robot as make_opw_robot
from opw_model import rigid_transform

from kr5sim import KR5, vector_to_pose
from kr5sim.kinematics import ik_batch as ik

PAPER_SECONDS = 4.338  # the paper's Table 4 time for the 100-step line
TOL_M = 1e-9


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def fail(msg):
    sys.exit(f"VERIFICATION FAILED: {msg}")


def verify(robot, opw_robot, poses, q_true, limits, rng):
    """Exit unless both solvers solve the same problem on `poses` (made from `q_true`)."""
    RigidTransform = rigid_transform()  # scipy's class, imported once the extra is known to be there
    lo, hi = limits.T
    q = rng.uniform(lo, hi, (1000, 6))
    fk_err = np.abs(opw_robot.batch_forward(q).as_matrix() - robot.fk(q)).max()
    if not fk_err < TOL_M:
        fail(f"OPW FK differs from kr5sim FK by {fk_err:.3g}")
    mine = ik.solve(poses, robot.a, robot.b, robot.alpha, limits, check=True)
    theirs = opw_robot.reach(RigidTransform.from_matrix(poses), joint_limits=limits, threads=1).joints
    exists = ~np.isnan(theirs).any(axis=-1)
    target = np.broadcast_to(poses[:, None, :3, 3], (*exists.shape, 3))[exists]
    opw_err = np.abs(opw_robot.batch_forward(theirs[exists]).as_matrix()[:, :3, 3] - target).max()
    kr5_err = np.nanmax(mine.residual_m)
    if not (kr5_err < TOL_M and opw_err < TOL_M):
        fail(f"branch position error kr5sim {kr5_err:.3g} m, opw {opw_err:.3g} m")
    if not np.array_equal(mine.exists.sum(axis=1), exists.sum(axis=1)) or not exists.any(axis=1).all():
        fail("the solvers disagree on how many branches exist")
    # the q that made each pose is one of its branches, in both solvers: the joint angles agree
    found = [np.nanmin(np.abs(wrap(b - q_true[:, None])).max(-1), axis=1).max() for b in (mine.q, theirs)]
    if not max(found) < 1e-6:
        fail(f"generating q not recovered (kr5sim {found[0]:.3g}, opw {found[1]:.3g} rad)")
    print(
        f"verified: FK max |dT| {fk_err:.1e} on 1000 q; branch position error kr5sim {kr5_err:.1e} m, "
        f"opw {opw_err:.1e} m on {exists.sum()} branches; generating q recovered to {max(found):.1e} rad"
    )


def machine_info():
    with open("/proc/cpuinfo") as f:
        cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "unknown")
    print(f"CPU {cpu}; python {platform.python_version()}; numpy {np.__version__}; ", end="")
    print(f"scipy {version('scipy')}; py-opw-kinematics {version('py-opw-kinematics')}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="number of random poses")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per method (best is kept)")
    parser.add_argument("--tool", type=float, default=0.0, metavar="B6", help="tool offset b6 [m]")
    parser.add_argument("--job-repeat", type=int, default=1000, help="timed runs of the Table 4 job")
    args = _common.parse(parser, n=1000, repeat=1, job_repeat=10)
    _common.require("py_opw_kinematics", "bench")
    RigidTransform = rigid_transform()  # scipy's class, imported once the extra is known to be there

    robot = KR5(tool_offset=args.tool)
    limits = np.array(robot.joint_limits)
    opw_robot = make_opw_robot(robot)
    rng = np.random.default_rng(args.seed)
    q_true = rng.uniform(limits[:, 0], limits[:, 1], (args.n, 6))
    poses = robot.fk(q_true)
    machine_info()
    print(f"N = {args.n} poses, seed {args.seed}, b6 = {args.tool} m, best of {args.repeat}, one thread")
    verify(robot, opw_robot, poses, q_true, limits, rng)

    rt = RigidTransform.from_matrix(poses)  # built once, outside the timed region
    dh = (robot.a, robot.b, robot.alpha, limits)
    methods = {
        "(a) kr5sim ik.solve(check=False)": lambda: ik.solve(poses, *dh, check=False),
        "(b) kr5sim ik.solve(check=True)": lambda: ik.solve(poses, *dh, check=True),
        "(c) opw reach(joint_limits)": lambda: opw_robot.reach(rt, joint_limits=limits, threads=1),
        "(d) opw reach()": lambda: opw_robot.reach(rt, threads=1),
    }
    secs = {name: best_of(fn, args.repeat) for name, fn in methods.items()}
    ref = secs["(c) opw reach(joint_limits)"]
    print(f"\n{'method':<34} {'seconds':>9} {'poses/s':>12} {'vs (c)':>8}")
    for name, t in secs.items():
        print(f"{name:<34} {t:>9.4f} {args.n / t:>12,.0f} {ref / t:>7.2f}x")
    t_a = secs["(a) kr5sim ik.solve(check=False)"]
    print(f"kr5sim ik (check=False) / opw reach(limits) = {ref / t_a:.2f}x")
    print(f"kr5sim ik (check=False) / opw reach(no limits) = {secs['(d) opw reach()'] / t_a:.2f}x")

    # paper Table 4 job: 100-step straight line, constant orientation Rz(pi), all 101 poses at once
    s = np.linspace(0.0, 1.0, 101)[:, None]
    start, end = np.array([0.8, -0.4, 1.0, 0.0, 0.0, np.pi]), np.array([0.6, 0.4, 1.0, 0.0, 0.0, np.pi])
    line = vector_to_pose((1 - s) * start + s * end)
    line_rt = RigidTransform.from_matrix(line)
    print(f"\npaper Table 4 job (101 poses, 100 steps), IK only, best of {args.job_repeat}:")
    jobs = {
        "kr5sim ik.solve(check=False)": lambda: ik.solve(line, *dh, check=False),
        "kr5sim ik.solve(check=True)": lambda: ik.solve(line, *dh, check=True),
        "opw reach(joint_limits)": lambda: opw_robot.reach(line_rt, joint_limits=limits, threads=1),
    }
    for name, fn in jobs.items():
        t = best_of(fn, args.job_repeat)
        print(f"{name:<34} {t * 1e3:>9.3f} ms  {PAPER_SECONDS / t:>10,.0f}x faster than the paper's 4.338 s")


if __name__ == "__main__":
    main()
