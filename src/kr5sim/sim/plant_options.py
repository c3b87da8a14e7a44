"""The plant that is not the model: what makes the simulated arm differ from its controller's model.

The true model (`apply_truth`) gets joint friction the controller does not know of; the controller's
model (`apply_belief`) gets link masses and inertias off by a seeded factor each; the reported state
(`measure`) is quantised and noisy, and the runner delays it and the servo input by whole physics
steps. `kr5sim.sim.plant_presets` holds the ideal plant and a realistic one, with the sources of
its assumptions, and reads plant files.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from numbers import Real
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import real, whole
from kr5sim.errors import InputError

Array = NDArray[np.float64]

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 7))  # the MJCF's hinge names, joints 1-6
MAX_DELAY_STEPS = 1000  # [physics steps] 2 s at the MJCF's 2 ms step
MAX_MASS_ERROR = 0.5  # mass_error must stay below it: a factor of 1 - 0.5 is no model at all
PER_JOINT = {  # field -> unit, for the messages
    "coulomb_nm": "N m",
    "viscous_nm_s_rad": "N m s/rad",
    "encoder_resolution_rad": "rad",
    "encoder_noise_rad": "rad",
    "velocity_noise_rad_s": "rad/s",
}
_ZEROS = (0.0,) * 6
FRICTION_SOLREF = 2.0  # [physics steps] the friction constraint's time constant: MuJoCo's stiffest stable
FRICTION_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)  # its impedance: near-rigid, so a held joint sticks


@dataclass(frozen=True)
class PlantOptions:
    """What makes the simulated arm differ from the controller's model; every default is the ideal plant.

    Per-joint fields (joints 1-6) take one number for all six.

    Attributes:
        name: shown in summaries.
        seed: every random draw (mass errors, measurement noise) comes from it.
        coulomb_nm: Coulomb friction [N m], the true model's dof_frictionloss.
        viscous_nm_s_rad: viscous friction [N m s/rad], added to the true model's dof_damping.
        encoder_resolution_rad: quantisation step of the reported angles [rad] (0: none).
        encoder_noise_rad: sd of white Gaussian noise on the reported angles [rad].
        velocity_noise_rad_s: sd of white Gaussian noise on the reported speeds [rad/s].
        measurement_delay_steps: the reported state is this many physics steps old [steps].
        command_delay_steps: the servo input takes effect this many physics steps late [steps].
        mass_error: the controller's model scales each link's mass and inertia by 1 + u,
            u ~ U(-mass_error, mass_error) per link 1-6 (`mass_factors`); the plant keeps the true
            ones [-].
        servo: the servo mode this plant asks for (None: the run's own).
    """

    name: str = "ideal"
    seed: int = 0
    coulomb_nm: tuple[float, ...] = _ZEROS
    viscous_nm_s_rad: tuple[float, ...] = _ZEROS
    encoder_resolution_rad: tuple[float, ...] = _ZEROS
    encoder_noise_rad: tuple[float, ...] = _ZEROS
    velocity_noise_rad_s: tuple[float, ...] = _ZEROS
    measurement_delay_steps: int = 0
    command_delay_steps: int = 0
    mass_error: float = 0.0
    servo: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError(f"must be a name (a non-empty str), got {self.name!r}", arg="name")
        object.__setattr__(self, "seed", whole(self.seed, "seed", minimum=0))
        for field, unit in PER_JOINT.items():
            object.__setattr__(self, field, _per_joint(getattr(self, field), field, unit))
        for field in ("measurement_delay_steps", "command_delay_steps"):
            steps = whole(getattr(self, field), field, minimum=0)
            if steps > MAX_DELAY_STEPS:
                raise InputError(
                    f"must be at most {MAX_DELAY_STEPS} physics steps, got {steps}: a delay is a few steps",
                    arg=field,
                )
            object.__setattr__(self, field, steps)
        error = real(self.mass_error, "mass_error")
        if not 0.0 <= error < MAX_MASS_ERROR:
            raise InputError(
                f"must be in [0, {MAX_MASS_ERROR:g}), got {error:g}: give the relative error, 0.1 for 10 %",
                arg="mass_error",
            )
        object.__setattr__(self, "mass_error", error)
        if self.servo is not None and not isinstance(self.servo, str):
            raise InputError(f"must be a servo mode's name or None, got {self.servo!r}", arg="servo")

    @property
    def ideal(self) -> bool:
        """True iff the plant is its controller's model: no friction, noise, delay, mass error or servo."""
        quiet = all(not any(getattr(self, field)) for field in PER_JOINT)
        delays = self.measurement_delay_steps + self.command_delay_steps
        return quiet and delays == 0 and self.mass_error == 0.0 and self.servo is None

    def apply_truth(self, model: mujoco.MjModel) -> mujoco.MjModel:
        """A copy of `model` with Coulomb friction as the arm dofs' frictionloss [N m] and viscous
        friction added to their damping [N m s/rad]; `model` itself when there is none.

        The friction constraint is made stiff (`FRICTION_SOLREF` steps, `FRICTION_SOLIMP`) so that a
        joint held below its Coulomb torque sticks: with MuJoCo's defaults (0.02 s, 0.9-0.95) it
        creeps, and a proportional servo's offset decays to nothing within seconds.

        Args:
            model: the compiled scene
        """
        if not any(self.coulomb_nm) and not any(self.viscous_nm_s_rad):
            return model
        truth = copy.copy(model)
        dofs = arm_dofs(model)
        truth.dof_frictionloss[dofs] = self.coulomb_nm
        truth.dof_solref[dofs] = (FRICTION_SOLREF * model.opt.timestep, 1.0)
        truth.dof_solimp[dofs] = FRICTION_SOLIMP
        truth.dof_damping[dofs] += np.array(self.viscous_nm_s_rad)
        return truth

    def apply_belief(self, model: mujoco.MjModel) -> mujoco.MjModel:
        """A copy of `model` with links 1-6's masses [kg] and inertias [kg m^2] scaled by `mass_factors`
        and its derived constants recomputed (mj_setConst); `model` itself when mass_error is 0.

        Args:
            model: the compiled scene
        """
        if self.mass_error == 0.0:
            return model
        belief = copy.copy(model)
        bodies = arm_bodies(model)
        factors = self.mass_factors()
        belief.body_mass[bodies] *= factors
        belief.body_inertia[bodies] *= factors[:, None]
        mujoco.mj_setConst(belief, mujoco.MjData(belief))
        return belief

    def mass_factors(self) -> Array:
        """(6,) the controller's link masses over the true ones, links 1-6: 1 + mass_error u, u (6,)
        uniform in [-1, 1) from default_rng([seed, 1]) (the same seed: the same pattern, scaled)."""
        u = np.random.default_rng([self.seed, 1]).uniform(-1.0, 1.0, 6)
        out: Array = 1.0 + self.mass_error * u
        return out

    def measurement_rng(self) -> np.random.Generator:
        """A fresh generator for `measure`: default_rng([seed, 2]), apart from the mass factors' stream."""
        return np.random.default_rng([self.seed, 2])

    def measure(self, q: ArrayLike, qdot: ArrayLike, rng: np.random.Generator) -> tuple[Array, Array]:
        """The reported (q [rad], qdot [rad/s]), each (..., 6), of the true (already delayed) state.

        q + N(0, encoder_noise_rad), rounded to the nearest multiple of encoder_resolution_rad (where it
        is > 0); qdot + N(0, velocity_noise_rad_s). Each state draws 12 standard normals from `rng`,
        whatever the sds: 6 for q (joints 1-6), then 6 for qdot; a batch (n, 6) draws as n calls do.

        Args:
            q: the true joint angles (..., 6) [rad]
            qdot: the true joint speeds (..., 6) [rad/s]
            rng: the generator to draw from (`measurement_rng`)
        """
        q_true = np.asarray(q, dtype=np.float64)
        qdot_true = np.asarray(qdot, dtype=np.float64)
        if q_true.shape[-1:] != (6,) or qdot_true.shape != q_true.shape:
            raise InputError(f"q, qdot must both be (..., 6), got {q_true.shape}, {qdot_true.shape}", arg="q")
        z = rng.standard_normal((*q_true.shape[:-1], 12))
        q_meas = q_true + z[..., :6] * np.array(self.encoder_noise_rad)
        step = np.array(self.encoder_resolution_rad)
        quantised = np.round(q_meas / np.where(step > 0, step, 1.0)) * step
        q_out: Array = np.where(step > 0, quantised, q_meas)
        qdot_out: Array = qdot_true + z[..., 6:] * np.array(self.velocity_noise_rad_s)
        return q_out, qdot_out

    def summary(self) -> dict[str, Any]:
        """JSON-ready: the fields by name (name first), per-joint ones as lists in their units."""
        out = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}


def _per_joint(value: Any, field: str, unit: str) -> tuple[float, ...]:
    """`value` (one number or 6) as 6 finite floats >= 0, else InputError naming `field`."""
    value = value.tolist() if isinstance(value, np.ndarray) else value
    if isinstance(value, Real) and not isinstance(value, bool):
        values = [value] * 6
    elif isinstance(value, list | tuple) and len(value) == 6:
        values = list(value)
    else:
        raise InputError(f"must be one number or 6 (joints 1-6) >= 0 [{unit}], got {_short(value)}", field)
    out = tuple(real(v, field) for v in values)
    if min(out) < 0.0:
        raise InputError(f"must be >= 0 [{unit}] on every joint, got {list(out)}", arg=field)
    return out


def _short(value: Any) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def arm_dofs(model: mujoco.MjModel) -> NDArray[np.intp]:
    """(6,) the dof indices of joints 1-6 in `model`."""
    return np.array([model.joint(name).dofadr[0] for name in ARM_JOINTS], dtype=np.intp)


def arm_bodies(model: mujoco.MjModel) -> NDArray[np.intp]:
    """(6,) the ids of the bodies joints 1-6 move (links 1-6)."""
    return np.array([model.joint(name).bodyid[0] for name in ARM_JOINTS], dtype=np.intp)
