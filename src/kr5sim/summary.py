"""Plain-text summaries of the model for the terminal."""

from __future__ import annotations

import numpy as np

from kr5sim.model import read_model_facts
from kr5sim.robot import KR5
from kr5sim.rotations import matrix_to_zyz


def format_table(header: list[str], rows: list[list[str]], left: int = 0) -> str:
    """A plain-text table: the first `left` columns left-aligned (text), the others right (numbers)."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        out = [
            c.ljust(w) if i < left else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ]
        return "  ".join(out).rstrip()

    lines = [line(header), "  ".join("-" * w for w in widths)]
    lines += [line(r) for r in rows]
    return "\n".join(lines)


def _alpha_text(alpha: float) -> str:
    """+pi/2, -pi/2 or 0 when alpha is one of those, else its value [rad]."""
    for text, value in (("+pi/2", np.pi / 2), ("-pi/2", -np.pi / 2), ("0", 0.0)):
        if abs(alpha - value) < 1e-12:
            return text
    return f"{alpha:.6f}"


def pose_text(pose: np.ndarray) -> str:
    """Position [m] and ZYZ angles [rad and deg] of a (4, 4) pose, two lines."""
    p = np.round(pose[:3, 3], 9) + 0.0  # no "-0.000000"
    zyz = np.round(matrix_to_zyz(pose[:3, :3]), 9) + 0.0
    deg = np.rad2deg(zyz)
    return (
        f"position [m]      X={p[0]:+.6f}  Y={p[1]:+.6f}  Z={p[2]:+.6f}\n"
        f"ZYZ [rad]       phi={zyz[0]:+.6f} theta={zyz[1]:+.6f} psi={zyz[2]:+.6f}"
        f"   [deg] {deg[0]:+.3f} {deg[1]:+.3f} {deg[2]:+.3f}"
    )


def model_summary(robot: KR5) -> str:
    """DH table with limits, speeds and masses, then the home pose."""
    facts = read_model_facts()
    rows = []
    for i in range(6):
        lo, hi = np.rad2deg(robot.joint_limits[i])
        rows.append(
            [
                str(i + 1),
                f"{robot.b[i]:.3f}",
                f"{robot.a[i]:.3f}",
                _alpha_text(float(robot.alpha[i])),
                f"{lo:.0f} .. {hi:.0f}",
                f"{np.rad2deg(robot.max_speed[i]):.0f}",
                f"{robot.link_masses[i]:.1f}",
            ]
        )
    table = format_table(
        [
            "i",
            "b_i [m]",
            "a_i [m]",
            "alpha_i",
            "theta_i range [deg]",
            "max speed [deg/s]",
            "mass [kg]",
        ],
        rows,
    )
    home = robot.home
    total = robot.base_mass + float(robot.link_masses.sum())
    return "\n".join(
        [
            "KUKA KR5 Arc (standard DH: T_i = Rz(theta_i) Tz(b_i) Tx(a_i) Rx(alpha_i))",
            table,
            f"base mass {robot.base_mass:.1f} kg, total {total:.1f} kg (estimates), "
            f"tool offset b6 = {robot.tool_offset:.3f} m, physics timestep {facts.timestep * 1e3:g} ms",
            "",
            "home pose, theta [deg] = " + " ".join(f"{v:g}" for v in np.rad2deg(home).round(6)),
            pose_text(robot.fk(home)),
            "wrist centre [m]  " + "  ".join(f"{v:+.6f}" for v in robot.wrist_center(home)),
            f"manipulability sqrt(det(J J^T)) = {float(robot.manipulability(home)):.6g}",
        ]
    )
