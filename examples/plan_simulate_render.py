"""Plan the paper's circle, simulate it in MuJoCo and render it, from Python in a few lines.

Run:  .venv/bin/python examples/plan_simulate_render.py [OUT_DIR]   (default renders/example_py)
"""

import sys
from pathlib import Path

import kr5sim  # first: it chooses the off-screen GL backend before mujoco is imported

out = Path(sys.argv[1] if len(sys.argv) > 1 else "renders/example_py")

robot = kr5sim.KR5()  # b6 = 0: the paper's end-effector point, the wrist centre
path = kr5sim.load_path("circle", speed=0.5, accel=2.0)  # the paper's circle with trapezoid ramps
planned = kr5sim.plan(robot, kr5sim.sample(path, rate=25), "analytic", criterion="first3")
print(f"plan: {len(planned.q)} ticks, planner error {planned.summary()['pos_err_max_mm']:.1e} mm")

log = kr5sim.simulate(planned, settle=0.2)  # pd-id servos, linear interpolation between ticks
print(f"simulated: max tracking error {log.summary['pos_err_max_mm']:.3f} mm")

still = kr5sim.write_still(log, out / "circle.png", size=(320, 180))
video = kr5sim.write_video(log, out / "circle.mp4", fps=15, size=(320, 180))
print(f"wrote {still} and {video}")
