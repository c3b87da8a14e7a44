"""Shared fixtures: the robot at the paper's b6 = 0 and at the real flange, and seeded samples."""

from __future__ import annotations

import numpy as np
import pytest

from kr5sim import KR5

FLANGE = 0.115  # the real KR5 flange beyond the wrist centre [m]


def random_q(robot: KR5, n: int, seed: int) -> np.ndarray:
    """n joint vectors drawn uniformly inside the joint limits [rad]."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits.T
    return rng.uniform(lo, hi, size=(n, 6))


@pytest.fixture(scope="session", params=[0.0, FLANGE], ids=["b6=0", "b6=0.115"])
def robot(request: pytest.FixtureRequest) -> KR5:
    return KR5(tool_offset=request.param)
