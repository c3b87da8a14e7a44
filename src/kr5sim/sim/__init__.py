"""The MuJoCo simulation: plant (scene and servos; plant_options: how it differs from the controller's
model) -> control (targets to servo inputs) -> engines (the plan through MuJoCo's rollout, or a
controller in the loop: controllers, closed_loop) -> runner (chunks checked by the monitor, kept by
the recorder) -> log (per-step arrays, summary, files written as the run goes)."""

from kr5sim.sim.clearance import SCREEN_MM, ContactWatch, check_plan, plan_clearance
from kr5sim.sim.clearance import summary as clearance_summary
from kr5sim.sim.collisions import (
    CollisionChecker,
    CollisionReport,
    Obstacle,
    add_obstacles,
    collision_scene,
    contacts,
    describe,
    first_collision,
    obstacles_of,
)
from kr5sim.sim.control import INTERPOLATIONS, check_interp
from kr5sim.sim.controller_loading import CONTROLLERS, load_controller
from kr5sim.sim.controllers import (
    Analytic,
    Clik,
    Command,
    Controller,
    Jacobian,
    Replay,
    ResolvedRate,
    Tick,
)
from kr5sim.sim.dynamics import InverseDynamics, inverse_dynamics
from kr5sim.sim.guard import TICK_BUDGET_S
from kr5sim.sim.log import LOG_FIELDS, RunSummary, SimLog, check_log_target
from kr5sim.sim.monitor import MAX_ERROR_MM, SPEED_TOLERANCE
from kr5sim.sim.options import LOG_BUDGET_MB, SETTLE_S, SimOptions
from kr5sim.sim.payload import KNOWN, NONE, RATED_KG, Payload, believed_at, make_payload
from kr5sim.sim.plant import DEFAULT_SERVO, SERVOS, Plant, check_servo, compiled_scene
from kr5sim.sim.plant_options import PlantOptions
from kr5sim.sim.plant_presets import PRESETS, load_plant
from kr5sim.sim.runner import RATE_RANGE, simulate

__all__ = [
    "CONTROLLERS",
    "DEFAULT_SERVO",
    "INTERPOLATIONS",
    "KNOWN",
    "LOG_BUDGET_MB",
    "LOG_FIELDS",
    "MAX_ERROR_MM",
    "NONE",
    "PRESETS",
    "RATED_KG",
    "RATE_RANGE",
    "SCREEN_MM",
    "SERVOS",
    "SETTLE_S",
    "SPEED_TOLERANCE",
    "TICK_BUDGET_S",
    "Analytic",
    "Clik",
    "CollisionChecker",
    "CollisionReport",
    "Command",
    "ContactWatch",
    "Controller",
    "InverseDynamics",
    "Jacobian",
    "Obstacle",
    "Payload",
    "Plant",
    "PlantOptions",
    "Replay",
    "ResolvedRate",
    "RunSummary",
    "SimLog",
    "SimOptions",
    "Tick",
    "add_obstacles",
    "believed_at",
    "check_interp",
    "check_log_target",
    "check_plan",
    "check_servo",
    "clearance_summary",
    "collision_scene",
    "compiled_scene",
    "contacts",
    "describe",
    "first_collision",
    "inverse_dynamics",
    "load_controller",
    "load_plant",
    "make_payload",
    "obstacles_of",
    "plan_clearance",
    "simulate",
]
