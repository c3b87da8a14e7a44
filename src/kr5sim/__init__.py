"""kr5sim: a MuJoCo testbed for robot manipulation through inverse kinematics on the KUKA KR5 Arc."""

from kr5sim import _gl

_gl.configure()  # before anything imports mujoco: it reads MUJOCO_GL on import

from kr5sim.angles import equivalent_in_limits, wrap_angle
from kr5sim.errors import InputError, Kr5simError, ModelError, UnreachableError
from kr5sim.ik import BRANCH_LABELS, IKResult
from kr5sim.model import load_mjmodel, read_model_facts, robot_xml, scene_xml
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

__version__ = "0.1.0"

__all__ = [
    "BRANCH_LABELS",
    "CRITERIA",
    "KR5",
    "BranchPath",
    "IKResult",
    "InputError",
    "Kr5simError",
    "ModelError",
    "UnreachableError",
    "equivalent_in_limits",
    "load_mjmodel",
    "make_pose",
    "matrix_to_quat",
    "matrix_to_zyz",
    "pose_from_vector",
    "pose_to_vector",
    "quat_to_matrix",
    "read_model_facts",
    "robot_xml",
    "rotation_angle",
    "scene_xml",
    "wrap_angle",
    "zyz_to_matrix",
]
