"""Every performance target of kr5sim in one run: each job against its baseline in the same process.

Run:  .venv/bin/python benchmarks/bench_targets.py [--rounds 5] [--poses 100000] [--quick] [--no-opw]
      [--smoke]
(rows 1-3 need the `bench` extra for py-opw-kinematics: pip install 'kr5sim[bench]'; without it, or
with --no-opw, it runs the rows that need no opw: 4-6, with row 3's analytic plan and KR5.follow timed
alone, and says in one line what it left out; --smoke: rows 1-4 on 2,000 poses, one round)

One thread (BLAS pinned), time.perf_counter, the minimum over --rounds interleaved rounds (each round
times every method of a row one after the other, so a machine that gets busier slows both). Rows:

1. 100k (--poses) random reachable poses, all branches: the default call `KR5.ik(T)` (FK residuals included)
   against py-opw-kinematics `reach(joint_limits)`. Target: >= 2x opw's throughput.
2. One pose per call, `KR5.ik(T)` on a (4, 4), against opw `inverse(RigidTransform.from_matrix(T))`,
   as a user holding a matrix calls it (opw's call on a prebuilt RigidTransform is printed too).
   Target: <= opw's latency (stretch 0.5x).
3. The paper's 100-step line: `plan(robot, samples, "analytic")` (IK, branch selection and the plan's
   diagnostics) against opw `batch_inverse(current_joints=home)`. Target: <= opw (stretch 0.5x). Also
   `KR5.follow` alone (IK + selection, the angles opw returns), against the same.
4. `plan(..., "clik")` on the same 100 steps against row 3's analytic plan. Target: <= 3x.
5. The video pipeline (`write_video`) against a bare update_scene + render loop, the paper's line
   and circle. Target: >= 0.9 of the bare loop's frames/s, both.
6. `kr5sim paper --repeats 1` (tables, figure, four videos) wall time, in a fresh process as a user
   runs it. Target: <= 8 s, half of the 16 s it took on this machine on 2026-12-14; the baseline run
   beside it is the same job with its videos rendered one after the other (`--jobs 1`).

Before timing, each row checks that both sides compute the same thing (same branches, same joint
angles, same files); any mismatch prints CROSS-CHECK FAILED and the script exits 1 at the end.
--quick runs rows 1-4 only (no rendering); where this process cannot render (MUJOCO_GL disabled, no GL
library), it says so in one line and does the same.
"""

import os

os.environ.update(dict.fromkeys(("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import hashlib
import platform
import subprocess
import sys
import tempfile
import time
from datetime import date
from importlib.metadata import version
from pathlib import Path

import _common
import numpy as np
from opw_model import opw_robot, rigid_transform

from kr5sim import KR5, plan
from kr5sim.planning import paper_line, sample

FAILURES: list[str] = []
ROWS: list[tuple[str, str, str, str, str, bool]] = []


def fail(message):
    FAILURES.append(message)
    print(f"CROSS-CHECK FAILED: {message}")


def rounds_min(methods, rounds, calls=1):
    """Seconds per call of each method: the minimum over interleaved rounds of `calls` calls each."""
    best = dict.fromkeys(methods, np.inf)
    for _ in range(rounds):
        for name, fn in methods.items():
            tic = time.perf_counter()
            for _ in range(calls):
                fn()
            best[name] = min(best[name], (time.perf_counter() - tic) / calls)
    return best


def row(job, ours, theirs, ratio, target, met):
    ROWS.append((job, ours, theirs, ratio, target, met))
    print(f"  {job}: {ours} vs {theirs} -> {ratio} (target {target}: {'met' if met else 'MISSED'})")


def wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def ik_rows(robot, opw, rounds, count):
    """Rows 1 and 2 on `count` random reachable poses."""
    RigidTransform = rigid_transform()  # scipy's class, imported once the extra is known to be there
    limits = np.array(robot.joint_limits)
    rng = np.random.default_rng(0)
    q_true = rng.uniform(limits[:, 0], limits[:, 1], (count, 6))
    poses = robot.fk(q_true)
    rts = RigidTransform.from_matrix(poses)
    mine = robot.ik(poses)
    theirs = opw.reach(rts, joint_limits=limits, threads=1).joints
    exists = ~np.isnan(theirs).any(axis=-1)
    if not np.array_equal(mine.exists.sum(axis=1), exists.sum(axis=1)):
        fail("batch: kr5sim and opw disagree on how many branches exist")
    # every opw branch is one of kr5sim's, angle for angle
    gap = np.abs(wrap(theirs[:, :, None, :] - mine.q[:, None, :, :])).max(axis=-1)  # (N, opw, kr5sim)
    if not np.nanmin(np.where(mine.exists[:, None, :], gap, np.inf), axis=-1)[exists].max() < 1e-9:
        fail("batch: an opw branch has no equal kr5sim branch")
    if not np.nanmax(mine.residual_m) < 1e-9:
        fail("batch: a kr5sim branch does not reproduce its pose")
    t = rounds_min(
        {"kr5sim": lambda: robot.ik(poses), "opw": lambda: opw.reach(rts, joint_limits=limits, threads=1)},
        rounds,
    )
    ratio = t["opw"] / t["kr5sim"]
    row(
        f"{count / 1e3:g}k poses, all branches, KR5.ik(T)",
        f"{count / t['kr5sim'] / 1e3:.0f}k/s",
        f"{count / t['opw'] / 1e3:.0f}k/s reach(joint_limits)",
        f"{ratio:.2f}x",
        ">= 2x",
        ratio >= 2.0,
    )

    one = poses[:1000]
    for k in range(0, len(one), 50):  # the single-pose path gives opw's solutions too
        sols = np.array(opw.inverse(RigidTransform.from_matrix(one[k])))
        res = robot.ik(one[k])
        for s in sols:
            if not (np.abs(wrap(s - res.q[res.exists])).max(axis=-1) < 1e-9).any():
                fail(f"single pose {k}: opw's solution {np.round(s, 4)} is none of kr5sim's branches")
    one_rt = [RigidTransform.from_matrix(p) for p in one]
    it = {"i": 0}

    def step():
        it["i"] = (it["i"] + 1) % len(one)
        return it["i"]

    t = rounds_min(
        {
            "kr5sim": lambda: robot.ik(one[step()]),
            "opw": lambda: opw.inverse(RigidTransform.from_matrix(one[step()])),
            "opw prebuilt": lambda: opw.inverse(one_rt[step()]),
        },
        rounds,
        calls=2000,
    )
    ratio = t["kr5sim"] / t["opw"]
    row(
        "one pose per call, KR5.ik(T) on a (4, 4)",
        f"{t['kr5sim'] * 1e6:.1f} us",
        f"{t['opw'] * 1e6:.1f} us inverse(from_matrix(T)) [{t['opw prebuilt'] * 1e6:.1f} us on a prebuilt"
        " RigidTransform]",
        f"{ratio:.2f}x",
        "<= 1x (stretch 0.5x)",
        ratio <= 1.0,
    )


def plan_rows(robot, opw, rounds):
    """Rows 3 and 4; with opw None (--no-opw), row 4 and row 3's kr5sim times alone."""
    samples = sample(paper_line(), steps=100)
    analytic = plan(robot, samples, "analytic")
    methods = {
        "analytic": lambda: plan(robot, samples, "analytic"),
        "follow": lambda: robot.follow(samples.pose),
        "clik": lambda: plan(robot, samples, "clik"),
    }
    if opw is not None:
        rts = rigid_transform().from_matrix(samples.pose)
        home = robot.home.tolist()
        theirs = np.asarray(opw.batch_inverse(rts, current_joints=home))
        gap = np.abs(analytic.q - theirs).max()
        if not gap < 1e-9:
            fail(f"paper line: the analytic plan and opw batch_inverse differ by {gap:.3g} rad")
        methods["opw"] = lambda: opw.batch_inverse(rts, current_joints=home)
    clik = plan(robot, samples, "clik")
    if not (np.abs(clik.q - analytic.q).max() < 1e-9 and clik.pos_error.max() < 1e-9):
        fail("paper line: clik does not converge on the analytic plan's joint angles")
    t = rounds_min(methods, rounds, calls=100)
    if opw is None:
        print(
            "  paper 100-step line (opw not measured, --no-opw): plan(..., 'analytic')"
            f" {t['analytic'] * 1e3:.3f} ms, KR5.follow {t['follow'] * 1e3:.3f} ms"
        )
    else:
        opw_rows(t)
    ratio = t["clik"] / t["analytic"]
    row(
        "paper 100-step line, plan(..., 'clik')",
        f"{t['clik'] * 1e3:.3f} ms",
        f"{t['analytic'] * 1e3:.3f} ms analytic plan",
        f"{ratio:.2f}x",
        "<= 3x",
        ratio <= 3.0,
    )


def opw_rows(t):
    """Row 3: the analytic plan and KR5.follow against opw's batch_inverse, from `plan_rows`' times."""
    ratio = t["analytic"] / t["opw"]
    row(
        "paper 100-step line, plan(..., 'analytic')",
        f"{t['analytic'] * 1e3:.3f} ms",
        f"{t['opw'] * 1e3:.3f} ms batch_inverse(current_joints=home)",
        f"{ratio:.2f}x",
        "<= 1x (stretch 0.5x)",
        ratio <= 1.0,
    )
    ratio = t["follow"] / t["opw"]
    row(
        "the same, IK + selection alone (KR5.follow, as opw returns angles alone)",
        f"{t['follow'] * 1e3:.3f} ms",
        f"{t['opw'] * 1e3:.3f} ms batch_inverse(current_joints=home)",
        f"{ratio:.2f}x",
        "<= 1x (stretch 0.5x)",
        ratio <= 1.0,
    )


def video_row(name, rounds):
    """write_video of the paper's `name` path against MuJoCo's Renderer drawing as many frames."""
    import mujoco

    from kr5sim import run
    from kr5sim.viz import video
    from kr5sim.viz.frames import FrameRenderer
    from kr5sim.viz.scene import DEFAULT_CAMERA, STATIC_GROUP, Scene

    size, fps = (640, 360), 30.0
    log = run(name)
    scene = Scene(log, fps)
    frames = len(scene)
    renderer = mujoco.Renderer(scene.model, size[1], size[0], max_geom=scene.model.ngeom + 500)
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
        renderer.scene.flags[flag] = 0
    option = mujoco.MjvOption()
    option.geomgroup[STATIC_GROUP] = 1
    camera = scene.model.camera(DEFAULT_CAMERA).id

    def bare_frame(k):
        scene.set_frame(k)
        renderer.update_scene(scene.data, camera=camera, scene_option=option)
        return renderer.render()

    ours = FrameRenderer(scene, *size)  # the pipeline's frames are the bare renderer's pixels
    for k in (0, frames // 2, frames - 1):
        if not np.array_equal(ours.render(k), bare_frame(k)):
            fail(f"{name}: the pipeline's frame {k} differs from mujoco.Renderer's")
    ours.close()
    scene.set_frame(frames // 2)  # the bare loop draws one mid-run state (half the trail) each time

    def bare():
        for _ in range(frames):
            renderer.update_scene(scene.data, camera=camera, scene_option=option)
            renderer.render()

    with tempfile.TemporaryDirectory() as tmp:
        t = rounds_min(
            {"bare": bare, "pipeline": lambda: video.write_video(log, Path(tmp) / "v.mp4", fps, size)},
            rounds,
        )
    renderer.close()
    ratio = t["bare"] / t["pipeline"]
    row(
        f"video pipeline, paper {name} ({frames} frames, 640x360)",
        f"{frames / t['pipeline']:.0f} frames/s write_video",
        f"{frames / t['bare']:.0f} frames/s bare update_scene + render",
        f"{ratio:.2f}",
        ">= 0.9",
        ratio >= 0.9,
    )


def paper_row(rounds):
    """`kr5sim paper` as a user runs it (a fresh process), against the same with --jobs 1."""
    command = [str(Path(sys.executable).with_name("kr5sim")), "paper", "--repeats", "1", "--out"]
    walls = {"parallel": np.inf, "serial": np.inf}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for name, extra in (("parallel", []), ("serial", ["--jobs", "1"])):
                out = Path(tmp) / f"{name}{r}"
                tic = time.perf_counter()
                subprocess.run([*command, str(out), *extra], check=True, capture_output=True)
                walls[name] = min(walls[name], time.perf_counter() - tic)
        for name in ("line_analytic.mp4", "line_jacobian.mp4", "circle_analytic.mp4", "circle_jacobian.mp4"):
            digests = {
                hashlib.sha256((Path(tmp) / run / name).read_bytes()).hexdigest() for run in os.listdir(tmp)
            }
            if len(digests) != 1:
                fail(f"kr5sim paper: {name} differs between runs")
    row(
        "kr5sim paper (tables, figure, four videos), wall",
        f"{walls['parallel']:.1f} s",
        f"{walls['serial']:.1f} s with --jobs 1",
        f"{walls['serial'] / walls['parallel']:.2f}x faster",
        "<= 8 s (half of 16 s on 2026-12-14)",
        walls["parallel"] <= 8.0,
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--paper-rounds", type=int, default=2, help="runs of kr5sim paper, each way")
    parser.add_argument("--quick", action="store_true", help="rows 1-4 only (no rendering)")
    parser.add_argument("--no-opw", action="store_true", help="only the rows that need no py-opw-kinematics")
    parser.add_argument("--poses", type=int, default=100_000, help="random poses of rows 1 and 2")
    args = _common.parse(parser, rounds=1, poses=2000, quick=True)
    if not args.no_opw:
        left_out = "rows 1-3 against opw left out, as with --no-opw"
        args.no_opw = _common.optional("py_opw_kinematics", "bench", left_out) is None
    problem = None if args.quick else _common.render_problem()
    if problem:  # rows 5 and 6 render videos
        print(
            f"{_common.script()} cannot render: {problem}; rows 5-6 left out, as with --quick",
            file=sys.stderr,
        )
        args.quick = True
    with open("/proc/cpuinfo") as f:
        cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "unknown")
    names = ("numpy", "mujoco") if args.no_opw else ("numpy", "mujoco", "py-opw-kinematics")
    versions = ", ".join(f"{name} {version(name)}" for name in names)
    print(f"{date.today()}, {cpu} x {os.cpu_count()}, Python {platform.python_version()}, {versions},")
    print(f"MUJOCO_GL {os.environ['MUJOCO_GL']}, one thread, min of {args.rounds} interleaved rounds")
    robot = KR5()
    opw = None if args.no_opw else opw_robot(robot)
    if opw is not None:
        ik_rows(robot, opw, args.rounds, args.poses)
    plan_rows(robot, opw, args.rounds)
    if not args.quick:
        for name in ("line", "circle"):
            video_row(name, args.rounds)
        paper_row(args.paper_rounds)
    print("\n| job | kr5sim | baseline | ratio | target | |\n|---|---|---|---|---|---|")
    for job, ours, theirs, ratio, target, met in ROWS:
        print(f"| {job} | {ours} | {theirs} | {ratio} | {target} | {'met' if met else 'MISSED'} |")
    if FAILURES:
        sys.exit(f"{len(FAILURES)} cross-check(s) failed")


if __name__ == "__main__":
    main()
