"""The package's one rule for a run's parts (kr5sim's docstring): `plant`, `controller`, `tool` and
`believed_payload` each take a built object, a name, a file, a number or None, exactly as it says,
and anything else is an InputError that names the argument and the forms it takes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import kr5sim
from kr5sim import KR5, InputError, PlantOptions, get_tool, simulate
from kr5sim.geometry import make_pose, vector_to_pose
from kr5sim.planning import line, plan, sample
from kr5sim.sim import PRESETS, Plant, load_controller, load_plant, make_payload
from kr5sim.sim.controller_loading import load_in_process
from kr5sim.sim.controllers import Analytic
from kr5sim.sim.payload import check_belief

LOAD = make_payload(3.0, [-80.0, 0.0, 0.0], [0.005, 0.01, 0.01], name="3 kg")


def test_the_rule_is_written_once_in_the_package_docstring() -> None:
    """The package docstring names the four arguments and the five forms."""
    doc = kr5sim.__doc__ or ""
    for word in ("`plant`", "`controller`", "`tool`", "`believed_payload`", "InputError"):
        assert word in doc
    for form in ("- a built object", "- a name", "- a file", "- a number", "- None"):
        assert form in doc


def test_plant_takes_an_object_a_name_a_file_and_none(tmp_path: Path) -> None:
    """A PlantOptions is used as is, a preset by name, a TOML file by str or Path, None is ideal."""
    options = PlantOptions(name="mine", mass_error=0.05)
    assert load_plant(options) is options
    assert load_plant("realistic") is PRESETS["realistic"]
    file = tmp_path / "rig.toml"
    file.write_text('base = "realistic"\nmass_error = 0.02\n', encoding="utf-8")
    for given in (str(file), file):
        read = load_plant(given)
        assert (read.name, read.mass_error, read.servo) == ("rig", 0.02, "cascade")
    assert load_plant(None) is PRESETS["ideal"]


@pytest.mark.parametrize("given", [3, 0.5, True, ["ideal"]])
def test_plant_refuses_a_number_or_a_list(given: object) -> None:
    """A plant is no number: the error names `plant` and lists the forms."""
    with pytest.raises(
        InputError, match=r"preset's name \('ideal', 'realistic'\), a TOML file or a PlantOptions"
    ) as err:
        load_plant(given)  # type: ignore[arg-type]
    assert err.value.arg == "plant"


def _hold(tick: kr5sim.Tick) -> np.ndarray:
    """A controller function: the previous target again."""
    return tick.previous


class Hold:
    """A controller class that takes an option."""

    def __init__(self, gain: float = 0.0) -> None:
        self.gain = gain

    def __call__(self, tick: kr5sim.Tick) -> np.ndarray:
        return tick.previous


def test_controller_takes_an_object_a_class_a_name_and_a_file(tmp_path: Path) -> None:
    """A callable is used as is, a class is made with the options, a built-in by name, a
    path/to/file.py:ATTR is imported (here in this process: load_controller hosts it elsewhere)."""
    assert load_controller(_hold) == (_hold, "_hold")
    made, name = load_controller(Hold, gain=0.5)
    assert isinstance(made, Hold) and made.gain == 0.5 and name == "Hold"
    analytic, name = load_controller("analytic")
    assert isinstance(analytic, Analytic) and name == "analytic"
    file = tmp_path / "mine.py"
    file.write_text(
        "class Mine:\n    def __call__(self, tick):\n        return tick.previous\n", encoding="utf-8"
    )
    spec = f"{file}:Mine"
    mine, name = load_in_process(spec)
    assert type(mine).__name__ == "Mine" and name == spec


@pytest.mark.parametrize("given", [3, 2.5, "mine.py", "no-such-controller"])
def test_controller_refuses_a_number_a_bare_file_and_an_unknown_name(given: object) -> None:
    """A controller is no number, and a file must name its ATTR: the error names `controller`."""
    with pytest.raises(InputError, match=r"MODULE:ATTR.*path/to/file\.py:ATTR") as err:
        load_controller(given)  # type: ignore[arg-type]
    assert err.value.arg == "controller"


def test_tool_takes_an_object_a_transform_a_name_a_file_a_number_and_none(tmp_path: Path) -> None:
    """A Tool as is, a (4, 4) flange-to-TCP transform, a library name, a TOML file (str or Path), b6 [m]
    as a number or as text, and None (the b6 `tool_offset`)."""
    torch = get_tool("torch")
    assert get_tool(torch) is torch and torch.name == "torch"
    flange_to_tcp = np.eye(4)
    flange_to_tcp[2, 3] = 0.2  # 200 mm out along the flange's z: 115 + 200 mm along axis 6
    assert get_tool(flange_to_tcp).frame6[:3, 3] == pytest.approx([0.0, 0.0, 0.315])
    file = tmp_path / "stub.toml"
    file.write_text('[tool]\nname = "stub"\nb6_m = 0.15\n', encoding="utf-8")
    for given in (str(file), file):
        assert (get_tool(given).name, get_tool(given).lever[2]) == ("stub", 0.15)
    for given in (0.115, np.float64(0.115), "0.115"):
        assert get_tool(given).axial and KR5(tool=given).tool_offset == 0.115
    assert get_tool(None, 0.1).lever[2] == 0.1 and KR5(0.1).tool.lever[2] == 0.1


def test_a_path_is_always_a_file() -> None:
    """A Path is read as a file, never looked up as a library name."""
    with pytest.raises(InputError, match="torch"):
        get_tool(Path("torch"))


@pytest.mark.parametrize("given", [{"b6_m": 0.1}, True, [[1.0, 0.0], [0.0, 1.0]], np.zeros((2, 4, 4))])
def test_tool_refuses_a_table_a_bool_and_a_wrong_shape(given: object) -> None:
    """Not one of the forms: the error names `tool` and lists them."""
    with pytest.raises(
        InputError, match=r"a Tool, b6 \[m\], a library name, a TOML file or a \(4, 4\)"
    ) as err:
        get_tool(given)  # type: ignore[arg-type]
    assert err.value.arg == "tool"


def test_believed_payload_takes_an_object_a_name_a_number_and_none() -> None:
    """A Payload as is, "known" the real load, "none" and None no load, a mass [kg] at the real load's
    centre of mass (its inertia scaled), or at the flange without a real load."""
    other = make_payload(1.0, [50.0, 0.0, 0.0])
    assert check_belief(other, LOAD) is other
    assert check_belief("known", LOAD) is LOAD
    assert check_belief("none", LOAD) is None and check_belief(None, LOAD) is None
    half = check_belief(1.5, LOAD)
    assert half is not None and (half.mass, half.com) == (1.5, LOAD.com)
    assert half.inertia == pytest.approx([0.5 * j for j in LOAD.inertia])
    alone = check_belief(2, None)
    assert alone is not None and (alone.mass, alone.com) == (2.0, (0.0, 0.0, 0.0))
    assert Plant(payload=LOAD, believed_payload=1.5).believed == half


@pytest.mark.parametrize("given", ["perhaps", "load.toml", [2.0], True])
def test_believed_payload_refuses_other_text_a_file_a_list_and_a_bool(given: object) -> None:
    """No file and no other word: the error names `believed_payload` and lists the forms."""
    with pytest.raises(
        InputError, match=r"'known' \(the real payload\), None or 'none' \(no load\), a mass"
    ) as err:
        check_belief(given, LOAD)  # type: ignore[arg-type]
    assert err.value.arg == "believed_payload"


def test_believed_payload_refuses_a_mass_over_the_rating() -> None:
    """A believed mass is checked as a payload's, and the error names `believed_payload`."""
    with pytest.raises(InputError, match="rated payload") as err:
        check_belief(9.0, LOAD)
    assert err.value.arg == "believed_payload"


def test_simulate_takes_the_number_and_none_forms() -> None:
    """`simulate` itself takes a believed mass and None for the controller (the precomputed one)."""
    robot = KR5()
    start = vector_to_pose([0.8, -0.4, 1.0, 0.0, 0.0, np.pi])  # the paper's line's start
    end = make_pose(start[:3, 3] + [0.0, 0.01, 0.0], start[:3, :3])
    planned = plan(robot, sample(line(start, end, 0.05), rate=25), "analytic")
    log = simulate(planned, payload=LOAD, believed_payload=1.5, controller=None, settle=0.1)
    assert log.summary["controller"] == "precomputed"
    assert log.summary["believed_payload"]["mass_kg"] == 1.5
    assert log.summary["believed_payload"]["com_mm"] == pytest.approx([-80.0, 0.0, 0.0])
