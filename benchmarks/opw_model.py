"""py-opw-kinematics set up as the KR5 Arc, for the benchmarks that compare against it (the `bench` extra).

OPW parameters giving joint angles equal to kr5sim's DH theta_i. Found by brute force: every offset in
{0, pi/2, pi, 3pi/2} and every flip pattern, keeping those where opw batch_forward equals robot.fk on
random q (b6 = 0 and 0.115). Two settings match, related by the wrist identity (q4 + pi, -q5, q6 + pi);
this is the one with fewer flips. c4 = b6 (OPW's c4 is the DH b6).
"""

import _common
import numpy as np

OPW_OFFSETS = (0.0, -np.pi / 2, -np.pi / 2, np.pi, 0.0, 0.0)
OPW_FLIPS = (False, True, True, False, False, False)


def opw_robot(robot):
    """An opw `Robot` (radians) with the geometry of a `kr5sim.KR5`; without py-opw-kinematics, one line
    naming the `bench` extra and exit 2 (`_common.require`)."""
    opw = _common.require("py_opw_kinematics", "bench")
    a, b = robot.a.tolist(), robot.b.tolist()  # OPW: a1=0.18, a2=-0.12, c1=0.4, c2=0.6, c3=0.62, c4=b6
    geometry = dict(a1=a[0], a2=-a[2], b=0.0, c1=b[0], c2=a[1], c3=b[3], c4=b[5])
    model = opw.KinematicModel(**geometry, offsets=OPW_OFFSETS, flip_axes=OPW_FLIPS)
    return opw.Robot(model, degrees=False)


def rigid_transform():
    """scipy's RigidTransform class, as opw takes poses (scipy >= 1.16, which py-opw-kinematics brings;
    imported here, not at a script's top, so that a script without the extra says so first)."""
    from scipy.spatial.transform import RigidTransform

    return RigidTransform
