"""kr5sim: a MuJoCo testbed for robot manipulation through inverse kinematics on the KUKA KR5 Arc.

Layers, each importing only those below it (`make lint` checks the contract): geometry ->
kinematics -> planning -> sim -> viz -> app. `errors` and `files` sit under all of them.
"""

from kr5sim.viz import gl as _gl

_gl.configure()  # before anything imports mujoco: it reads MUJOCO_GL on import (kr5sim.viz does it too)

from kr5sim.app import run, write_plan
from kr5sim.errors import (
    InputError,
    Kr5simError,
    Kr5simWarning,
    ModelError,
    PlanningError,
    RenderError,
    SimulationError,
    UnreachableError,
)
from kr5sim.geometry import (
    equivalent_in_limits,
    make_pose,
    matrix_to_quat,
    matrix_to_zyz,
    pose_from_vector,
    pose_to_vector,
    quat_to_matrix,
    rotation_angle,
    wrap_angle,
    zyz_to_matrix,
)
from kr5sim.kinematics import (
    BRANCH_LABELS,
    CRITERIA,
    KR5,
    BranchPath,
    IKResult,
    load_mjmodel,
    read_model_facts,
    robot_xml,
    scene_xml,
)
from kr5sim.planning import (
    PLANNERS,
    CartesianPath,
    Circle,
    Line,
    Path,
    Plan,
    PlanSummary,
    Samples,
    load_path,
    plan,
    sample,
)
from kr5sim.sim import Plant, RunSummary, SimLog, simulate
from kr5sim.viz import Camera, write_still, write_video

__version__ = "0.2.0"

__all__ = [
    "BRANCH_LABELS",
    "CRITERIA",
    "KR5",
    "PLANNERS",
    "BranchPath",
    "Camera",
    "CartesianPath",
    "Circle",
    "IKResult",
    "InputError",
    "Kr5simError",
    "Kr5simWarning",
    "Line",
    "ModelError",
    "Path",
    "Plan",
    "PlanSummary",
    "PlanningError",
    "Plant",
    "RenderError",
    "RunSummary",
    "Samples",
    "SimLog",
    "SimulationError",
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
    "run",
    "sample",
    "scene_xml",
    "simulate",
    "wrap_angle",
    "write_plan",
    "write_still",
    "write_video",
    "zyz_to_matrix",
]
