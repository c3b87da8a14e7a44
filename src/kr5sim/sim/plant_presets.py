"""The plant presets and plant files: `PRESETS` (ideal, realistic), the realistic preset's
assumptions and their sources (`SOURCES`), and `load_plant` of a preset's name or a TOML file.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

from kr5sim.errors import InputError
from kr5sim.files import read_toml
from kr5sim.sim.plant_options import PlantOptions, _short

# The realistic preset's numbers. Drive limits (models/kr5_arc.xml) 764, 764, 188, 31.4, 19.6, 11.8 N m
# and rated speeds 154, 154, 228, 343, 384, 721 deg/s; tests/test_plant_options.py checks the ratios.
_STEP_S = 0.002  # [s] the MJCF's physics step (a test checks it)
_COUNT_RAD = 2.0 * math.pi / (2**14 * 100)  # 14 bits per motor turn through a 100:1 gear: 3.8e-6 rad
_NOISE_RAD = 0.5 * _COUNT_RAD
_VELOCITY_RAD_S = math.sqrt(2.0 * (_COUNT_RAD**2 / 12.0 + _NOISE_RAD**2)) / _STEP_S  # 1.6e-3 rad/s

PRESETS: dict[str, PlantOptions] = {
    "ideal": PlantOptions(),
    "realistic": PlantOptions(
        name="realistic",
        coulomb_nm=(23.0, 23.0, 5.6, 0.94, 0.59, 0.35),
        viscous_nm_s_rad=(5.7, 5.7, 0.95, 0.10, 0.059, 0.019),
        encoder_resolution_rad=(_COUNT_RAD,) * 6,
        encoder_noise_rad=(_NOISE_RAD,) * 6,
        velocity_noise_rad_s=(_VELOCITY_RAD_S,) * 6,
        measurement_delay_steps=1,
        command_delay_steps=1,
        mass_error=0.1,
        servo="cascade",
    ),
}
"""The plant presets: ideal (the controller's model) and realistic (friction, encoder, delays, mass error,
cascade servo)."""

SOURCES: dict[str, str] = {
    "coulomb_nm": "Assumed: 3 % of each joint's drive limit. Identified industrial joints show Coulomb"
    " friction of a few percent of rated torque, varying with load and temperature (Bittencourt &"
    " Gunnarsson 2012, ABB robots; Swevers, Verdonck & De Schutter 2007).",
    "viscous_nm_s_rad": "Assumed: 2 % of the drive limit at the joint's rated speed, on top of the MJCF's"
    " damping of 2 N m s/rad (viscous friction model: Armstrong-Helouvry, Dupont & Canudas de Wit 1994).",
    "encoder_resolution_rad": "Assumed: 2^14 counts per motor turn (a resolver read by a 10-16 bit"
    " resolver-to-digital converter, such as Analog Devices' AD2S1210) through a 100:1 gear: 3.8e-6 rad.",
    "encoder_noise_rad": "Assumed: half a count of jitter, below the quantisation step.",
    "velocity_noise_rad_s": "Speed by differencing the angle over one 2 ms step: sd = sqrt(2 (count^2/12"
    " + noise^2)) / 2 ms = 1.6e-3 rad/s (quantisation as uniform noise; Franklin, Powell & Workman,"
    " Digital Control of Dynamic Systems, 1998).",
    "measurement_delay_steps": "Assumed: one 2 ms physics step, the shortest delay this plant can"
    " express; a drive's feedback path to its position loop is a sample or less.",
    "command_delay_steps": "Assumed: one 2 ms physics step; KUKA's own cycle is longer (IPO 12 ms on the"
    " KR C2, 4 ms on the KR C4; RSI 4 or 12 ms), so this understates it.",
    "mass_error": "Assumed: +-10 % per link (the model's link masses are themselves estimates, see"
    " models/README.md), within the 5-15 % that identified and CAD masses of such arms commonly differ by.",
    "servo": "Industrial drives close cascaded position, velocity and current loops (Ellis, Control"
    " System Design Guide, 2004).",
}


def load_plant(spec: PlantOptions | str | os.PathLike[str] | None) -> PlantOptions:
    """The plant options of `spec`: None or a preset's name (`PRESETS`), a `PlantOptions`, or a TOML
    file (a name ending in .toml, or an existing file) whose keys are the fields plus `base`.

    Args:
        spec: a preset's name, a `PlantOptions`, a TOML file, or None (the ideal plant)

    Raises:
        InputError: none of these, or a file that is not a valid plant.
    """
    if spec is None:
        return PRESETS["ideal"]
    if isinstance(spec, PlantOptions):
        return spec
    if not isinstance(spec, str | os.PathLike):
        raise InputError(
            f"must be a preset's name ({_choices()}), a TOML file or a PlantOptions, got"
            f" {type(spec).__name__} {_short(spec)}",
            arg="plant",
        )
    text = os.fspath(spec)
    if isinstance(spec, str) and text in PRESETS:
        return PRESETS[text]
    file = Path(text)
    try:
        exists, is_dir = file.exists(), file.is_dir()
    except OSError:  # a name too long, say
        exists, is_dir = False, False
    if is_dir:
        raise InputError("is a folder: give a TOML file or a preset's name", arg="plant", value=text)
    if not exists:
        kind = "no such file" if text.endswith(".toml") else "not a preset nor a file"
        raise InputError(f"{kind}: give {_choices()} or an existing TOML file", arg="plant", value=text)
    return _read_file(file)


def _read_file(file: Path) -> PlantOptions:
    """The options a TOML file gives: its `base` preset (default ideal) with its keys over it."""
    data = read_toml(file, "the plant file", arg="plant")
    fields = [f.name for f in dataclasses.fields(PlantOptions)]
    known = ["base", *fields]
    for key in data:
        if key not in known:
            raise InputError(f"{file}: unknown key {key!r} (known keys: {', '.join(known)})", arg="plant")
    base = data.pop("base", "ideal")
    if not isinstance(base, str) or base not in PRESETS:
        raise InputError(f"{file}: base: must be one of {_choices()}, got {_short(base)}", arg="plant")
    data.setdefault("name", file.stem)
    try:
        return dataclasses.replace(PRESETS[base], **data)
    except InputError as exc:
        raise InputError(f"{file}: {exc.arg}: {exc.message}", arg="plant") from None


def _choices() -> str:
    return ", ".join(repr(name) for name in PRESETS)
