"""The MuJoCo simulation: plant (scene and servos) -> control (targets to servo inputs) -> runner
(rollout in chunks, checked by the monitor, kept by the recorder) -> log (per-step arrays, summary,
files written as the run goes)."""

from kr5sim.sim.control import INTERPOLATIONS
from kr5sim.sim.log import LOG_FIELDS, RunSummary, SimLog, check_log_target
from kr5sim.sim.monitor import MAX_ERROR_MM, SPEED_TOLERANCE
from kr5sim.sim.payload import KNOWN, RATED_KG, Payload, make_payload
from kr5sim.sim.plant import DEFAULT_SERVO, SERVOS, Plant, Servo, compiled_scene
from kr5sim.sim.runner import LOG_BUDGET_MB, RATE_RANGE, SETTLE_S, simulate

__all__ = [
    "DEFAULT_SERVO",
    "INTERPOLATIONS",
    "KNOWN",
    "LOG_BUDGET_MB",
    "LOG_FIELDS",
    "MAX_ERROR_MM",
    "RATED_KG",
    "RATE_RANGE",
    "SERVOS",
    "SETTLE_S",
    "SPEED_TOLERANCE",
    "Payload",
    "Plant",
    "RunSummary",
    "Servo",
    "SimLog",
    "check_log_target",
    "compiled_scene",
    "make_payload",
    "simulate",
]
