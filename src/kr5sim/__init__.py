"""kr5sim: a MuJoCo testbed for robot manipulation through inverse kinematics on the KUKA KR5 Arc.

Layers, each importing only those below it (`make lint` checks the contract): testing -> app ->
experiment -> krl -> viz -> sim -> planning -> kinematics -> geometry; `files`, `processes`,
`checks`, `lazy` and `errors` sit under all of them.

The public names load on first use (`kr5sim.KR5` imports the kinematics, and mujoco with it), so
`import kr5sim` is quick and an interrupt while loading is the command line's to report.

One rule for a run's parts. `plant`, `controller`, `tool` and `believed_payload` (of `run` and
`simulate`; `tool` of `KR5` and `get_tool` too) each take one of five forms; files and the command
line give the same names, files and numbers as text:

- a built object, used as it is: a `PlantOptions`; a controller (a callable `controller(tick)`, or a
  class, made with `controller_options`); a `Tool`, or a (4, 4) flange-to-TCP transform [m]; a
  `Payload` (`kr5sim.sim.make_payload`).
- a name: a plant preset (`kr5sim.sim.PRESETS`: ideal, realistic); a controller (`CONTROLLERS`); a
  tool of the library (`tool_names()`); "known" (the real load) or "none" (no load).
- a file: a plant's or a tool's TOML file (a str ending in .toml or naming an existing file, or any
  os.PathLike); a controller's `path/to/file.py:ATTR` or `MODULE:ATTR` (ATTR a class, a function or
  a callable object).
- a number: the tool's b6 [m] (the paper's shorthand; also as text, "0.115"); the believed payload's
  mass [kg], at the real load's centre of mass. A plant or a controller is no number.
- None: the ideal plant; the precomputed controller (the plan's own targets); the tool b6 =
  `tool_offset`; no believed load (believed_payload's default is "known").

A name wins over a file of that name. Anything else is an `InputError` whose `.arg` is the argument
and whose message lists the forms it takes.
"""

from typing import TYPE_CHECKING, Any

from kr5sim.lazy import installed_version, loader
from kr5sim.viz import gl as _gl

_gl.configure()  # before anything imports mujoco: it reads MUJOCO_GL on import

from kr5sim.errors import (
    CollisionError,
    ContactError,
    ControllerError,
    DivergedError,
    InfeasibleError,
    InputError,
    Kr5simError,
    Kr5simWarning,
    ModelError,
    PlanningError,
    RenderError,
    SimulationError,
    UnreachableError,
)

if TYPE_CHECKING:
    __version__: str  # the installed distribution's (importlib.metadata), read on first use

    from kr5sim.app import compare, write_comparison, write_plan
    from kr5sim.experiment import RunConfig, run
    from kr5sim.geometry import (
        abc_to_matrix,
        equivalent_in_limits,
        kuka_axes_to_theta,
        kuka_to_pose,
        make_pose,
        matrix_to_abc,
        matrix_to_quat,
        matrix_to_zyz,
        pose_to_kuka,
        pose_to_vector,
        quat_to_matrix,
        rotation_angle,
        theta_to_kuka_axes,
        vector_to_pose,
        wrap_angle,
        zyz_to_matrix,
    )
    from kr5sim.kinematics import (
        BRANCH_LABELS,
        CRITERIA,
        KR5,
        BranchPath,
        IKResult,
        Tool,
        get_tool,
        load_mjmodel,
        read_model_facts,
        robot_xml,
        scene_xml,
        tool_names,
    )
    from kr5sim.planning import (
        PLANNERS,
        CartesianPath,
        Circle,
        Line,
        Plan,
        PlanSummary,
        Samples,
        load_path,
        plan,
        sample,
    )
    from kr5sim.sim import (
        CONTROLLERS,
        Command,
        Plant,
        PlantOptions,
        RunSummary,
        SimLog,
        SimOptions,
        Tick,
        simulate,
    )
    from kr5sim.viz import Camera, plot_errors, plot_plan, plot_run, view, write_still, write_video

_EXPORTS = {
    "BRANCH_LABELS": "kr5sim.kinematics",
    "BranchPath": "kr5sim.kinematics",
    "CONTROLLERS": "kr5sim.sim",
    "CRITERIA": "kr5sim.kinematics",
    "Camera": "kr5sim.viz",
    "CartesianPath": "kr5sim.planning",
    "Circle": "kr5sim.planning",
    "Command": "kr5sim.sim",
    "IKResult": "kr5sim.kinematics",
    "KR5": "kr5sim.kinematics",
    "Line": "kr5sim.planning",
    "PLANNERS": "kr5sim.planning",
    "Plan": "kr5sim.planning",
    "PlanSummary": "kr5sim.planning",
    "Plant": "kr5sim.sim",
    "PlantOptions": "kr5sim.sim",
    "RunSummary": "kr5sim.sim",
    "Samples": "kr5sim.planning",
    "SimLog": "kr5sim.sim",
    "Tick": "kr5sim.sim",
    "Tool": "kr5sim.kinematics",
    "get_tool": "kr5sim.kinematics",
    "tool_names": "kr5sim.kinematics",
    "abc_to_matrix": "kr5sim.geometry",
    "equivalent_in_limits": "kr5sim.geometry",
    "kuka_axes_to_theta": "kr5sim.geometry",
    "load_mjmodel": "kr5sim.kinematics",
    "load_path": "kr5sim.planning",
    "make_pose": "kr5sim.geometry",
    "matrix_to_abc": "kr5sim.geometry",
    "matrix_to_quat": "kr5sim.geometry",
    "matrix_to_zyz": "kr5sim.geometry",
    "plan": "kr5sim.planning",
    "kuka_to_pose": "kr5sim.geometry",
    "vector_to_pose": "kr5sim.geometry",
    "pose_to_kuka": "kr5sim.geometry",
    "pose_to_vector": "kr5sim.geometry",
    "quat_to_matrix": "kr5sim.geometry",
    "read_model_facts": "kr5sim.kinematics",
    "robot_xml": "kr5sim.kinematics",
    "rotation_angle": "kr5sim.geometry",
    "theta_to_kuka_axes": "kr5sim.geometry",
    "run": "kr5sim.experiment",
    "RunConfig": "kr5sim.experiment",
    "SimOptions": "kr5sim.sim",
    "compare": "kr5sim.app",
    "write_comparison": "kr5sim.app",
    "plot_errors": "kr5sim.viz",
    "plot_plan": "kr5sim.viz",
    "plot_run": "kr5sim.viz",
    "view": "kr5sim.viz",
    "sample": "kr5sim.planning",
    "scene_xml": "kr5sim.kinematics",
    "simulate": "kr5sim.sim",
    "wrap_angle": "kr5sim.geometry",
    "write_plan": "kr5sim.app",
    "write_still": "kr5sim.viz",
    "write_video": "kr5sim.viz",
    "zyz_to_matrix": "kr5sim.geometry",
}


_SUBPACKAGES = (
    "app",
    "checks",
    "experiment",
    "files",
    "geometry",
    "kinematics",
    "planning",
    "sim",
    "testing",
    "viz",
)


_load = loader("kr5sim", globals(), _EXPORTS, _SUBPACKAGES)


def __getattr__(name: str) -> Any:
    """A public name, loaded on first use; `__version__` is read from the installed distribution then
    (importlib.metadata takes longer to import than kr5sim itself)."""
    if name == "__version__":
        globals()[name] = version = installed_version()
        return version
    return _load(name)


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, "__version__"})


__all__ = [
    "BRANCH_LABELS",
    "CONTROLLERS",
    "CRITERIA",
    "KR5",
    "PLANNERS",
    "BranchPath",
    "Camera",
    "CartesianPath",
    "Circle",
    "CollisionError",
    "Command",
    "ContactError",
    "ControllerError",
    "DivergedError",
    "IKResult",
    "InfeasibleError",
    "InputError",
    "Kr5simError",
    "Kr5simWarning",
    "Line",
    "ModelError",
    "Plan",
    "PlanSummary",
    "PlanningError",
    "Plant",
    "PlantOptions",
    "RenderError",
    "RunConfig",
    "RunSummary",
    "Samples",
    "SimLog",
    "SimOptions",
    "SimulationError",
    "Tick",
    "Tool",
    "UnreachableError",
    "abc_to_matrix",
    "compare",
    "equivalent_in_limits",
    "get_tool",
    "kuka_axes_to_theta",
    "kuka_to_pose",
    "load_mjmodel",
    "load_path",
    "make_pose",
    "matrix_to_abc",
    "matrix_to_quat",
    "matrix_to_zyz",
    "plan",
    "plot_errors",
    "plot_plan",
    "plot_run",
    "pose_to_kuka",
    "pose_to_vector",
    "quat_to_matrix",
    "read_model_facts",
    "robot_xml",
    "rotation_angle",
    "run",
    "sample",
    "scene_xml",
    "simulate",
    "theta_to_kuka_axes",
    "tool_names",
    "vector_to_pose",
    "view",
    "wrap_angle",
    "write_comparison",
    "write_plan",
    "write_still",
    "write_video",
    "zyz_to_matrix",
]
