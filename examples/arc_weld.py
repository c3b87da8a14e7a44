"""Arc welding: a seam (two lines and an arc) on a workpiece placed in a BASE frame, welded with the
library's torch as the tool, carrying its 3.5 kg; the controller knowing the load, and not.

Run:  .venv/bin/python examples/arc_weld.py [OUT_DIR]   (default renders/example: arc_weld.png)
"""

import sys
from pathlib import Path

import kr5sim  # first: it chooses the off-screen GL backend before mujoco is imported
from kr5sim.sim import make_payload

out = Path(sys.argv[1] if len(sys.argv) > 1 else "renders/example")
seam = kr5sim.load_path(str(Path(__file__).with_name("arc_weld.toml")))  # base frame, tool = "torch"
torch = make_payload(**seam.payload, name="torch")  # the task file's load: 3.5 kg, 150 mm out

robot = kr5sim.KR5(tool=seam.tool)
planned = kr5sim.plan(robot, kr5sim.sample(seam, rate=25), "analytic")
print(f"seam: {seam.length:.3f} m in {seam.duration:.1f} s, {len(planned.q)} ticks, tool {robot.tool.name!r}")
for label, believed in (("known", kr5sim.sim.KNOWN), ("unknown", None)):
    log = kr5sim.simulate(planned, payload=torch, believed_payload=believed)
    s = log.summary
    print(
        f"torch load {label:7s}: tracking error max {s['pos_err_max_mm']:.3f} mm, rms"
        f" {s['pos_err_rms_mm']:.3f} mm, final {s['pos_err_final_mm']:.3f} mm;"
        f" peak torque ratio {max(s['torque_peak_ratio_per_joint']):.2f}"
    )
    if label == "known":
        still = kr5sim.write_still(log, out / "arc_weld.png", size=(480, 270))
print(f"wrote {still}")
