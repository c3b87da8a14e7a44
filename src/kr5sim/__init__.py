"""kr5sim: a MuJoCo testbed for robot manipulation through inverse kinematics on the KUKA KR5 Arc."""

from kr5sim import _gl

_gl.configure()  # before anything imports mujoco: it reads MUJOCO_GL on import

from kr5sim.angles import equivalent_in_limits, wrap_angle
from kr5sim.errors import InputError, Kr5simError, ModelError, UnreachableError
from kr5sim.ik import BRANCH_LABELS, IKResult
from kr5sim.model import load_mjmodel, read_model_facts, robot_xml, scene_xml
from kr5sim.paths import Circle, Line, Path, Samples, sample
from kr5sim.planners import PLANNERS, Plan, plan
from kr5sim.robot import KR5
from kr5sim.rotations import (
    make_pose,
    matrix_to_quat,
    matrix_to_zyz,
    pose_from_vector,
    pose_to_vector,
    quat_to_matrix,
    rotation_angle,
    zyz_to_matrix,
)
from kr5sim.selection import CRITERIA, BranchPath
from kr5sim.tasks import load_path

__version__ = "0.1.0"

__all__ = [
    "BRANCH_LABELS",
    "CRITERIA",
    "KR5",
    "PLANNERS",
    "BranchPath",
    "Circle",
    "IKResult",
    "InputError",
    "Kr5simError",
    "Line",
    "ModelError",
    "Path",
    "Plan",
    "Samples",
    "UnreachableError",
    "equivalent_in_limits",
    "load_mjmodel",
    "load_path",
    "make_pose",
    "matrix_to_quat",
    "matrix_to_zyz",
    "plan",
    "pose_from_vector",
    "pose_to_vector",
    "quat_to_matrix",
    "read_model_facts",
    "robot_xml",
    "rotation_angle",
    "sample",
    "scene_xml",
    "wrap_angle",
    "zyz_to_matrix",
]
