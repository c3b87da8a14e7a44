"""`RunConfig`: one value holds a run's options, and the command line, the sweep and compare derive
from it."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
from typing import Any

import numpy as np
import pytest

import kr5sim
import kr5sim.app.compare as compare_module
from kr5sim import InputError, RunConfig
from kr5sim.app.cli import main
from kr5sim.app.cli.options import add_config_flags, config_from_args
from kr5sim.app.cli.parser import build_parser
from kr5sim.app.sweep import results, spec
from kr5sim.experiment import COMMANDS, axes, compare_keys, config_options, prepare
from kr5sim.experiment.config import option
from kr5sim.planning import BUILTIN_ACCEL, load_path


def _flags_of(parser: argparse.ArgumentParser) -> set[str]:
    return {flag for action in parser._actions for flag in action.option_strings}


def _subparser(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    parser: argparse.ArgumentParser = sub.choices[name]
    return parser


@dataclasses.dataclass(frozen=True)
class Wobbly(RunConfig):
    """A config with one more option, as a contributor would add it."""

    wobble_hz: float = option(
        0.0, float, flag="--wobble", unit="Hz", metavar="HZ", number=True, axis=True, help="a new option"
    )


def test_every_run_flag_comes_from_a_field() -> None:
    """Each field with a flag for `run` is a flag of `kr5sim run`, and so for view, compare and plan."""
    for command in COMMANDS:
        have = _flags_of(_subparser(command))
        for name, (_, meta) in config_options().items():
            if meta.flag is not None and command in meta.commands:
                assert meta.flag in have, (command, name)


def test_one_new_field_shows_up_in_the_flags_the_axes_and_compare_keys() -> None:
    """A field added to the config is a flag of run, a sweep axis and a compare key, with no other edit."""
    parser = argparse.ArgumentParser()
    add_config_flags(parser, "run", cls=Wobbly)
    assert "--wobble" in _flags_of(parser)
    assert "wobble_hz" in axes(Wobbly) and "wobble_hz" in compare_keys(Wobbly)
    args = parser.parse_args(["--wobble", "3", "--rate", "50"])
    config = config_from_args(args, "run", cls=Wobbly)
    assert isinstance(config, Wobbly) and config.wobble_hz == 3.0 and config.rate == 50.0
    assert "wobble_hz" not in axes() and "wobble_hz" not in compare_keys()


def test_the_sweep_the_results_and_compare_list_the_configs_axes() -> None:
    """The sweep's axes, the results' input columns and compare's keys are the config's."""
    assert tuple(spec.AXES) == axes() == results.INPUTS
    assert compare_module.CONFIG_KEYS == compare_keys()
    assert set(compare_keys()) == {*axes(), "believed_payload", "label"}


def test_a_config_and_keywords_are_the_same_run() -> None:
    """kr5sim.run(RunConfig(...)) and kr5sim.run(**fields) give the same log."""
    one = kr5sim.run(RunConfig(path="line", rate=50, speed=1.0, settle=0.1))
    two = kr5sim.run(path="line", rate=50, speed=1.0, settle=0.1)
    np.testing.assert_array_equal(one.q, two.q)
    assert one.summary["config"] == two.summary["config"]
    assert one.summary["config"]["rate"] == 50.0 and one.summary["config"]["path"] == "line"


def test_plan_and_run_mean_one_path_by_line() -> None:
    """The built-in line has the same ramps to load_path, prepare (plan and run) and the config."""
    by_name = load_path("line")
    assert np.all(by_name.accels == BUILTIN_ACCEL)
    setup = prepare(RunConfig())
    assert setup.path.duration == pytest.approx(by_name.duration)
    assert prepare(RunConfig(accel=0)).path.duration == pytest.approx(by_name.length / 0.25)


def test_plan_and_run_print_the_same_duration(capsys: pytest.CaptureFixture[str]) -> None:
    """`kr5sim plan` and `kr5sim run` time the line alike (3.55 s with its ramps)."""
    assert main(["plan", "--json", "--rate", "25"]) == 0
    planned = json.loads(capsys.readouterr().out)["summary"]["duration_s"]
    assert main(["run", "--json", "--settle", "0"]) == 0
    ran = json.loads(capsys.readouterr().out)["summary"]["path_duration_s"]
    assert planned == pytest.approx(ran, abs=1 / 25) and ran == pytest.approx(3.548, abs=1e-3)


def test_a_rate_above_the_physics_is_refused_when_the_config_is_made() -> None:
    """A control rate above the physics rate fails when the config is built, naming the field."""
    with pytest.raises(InputError, match="above the 500 Hz physics rate") as caught:
        RunConfig(rate=1000)
    assert caught.value.arg == "rate"


@pytest.mark.parametrize(
    ("changes", "arg"),
    [
        ({"speed": 0.5, "duration": 2.0}, "duration"),
        ({"planner": "newton"}, "planner"),
        ({"payload": 9.0}, "payload"),
        ({"payload_com_mm": (0, 0, 50)}, "payload_com_mm"),
        ({"q_start": (0.0, 1.0)}, "q_start"),
        ({"believed_payload": "perhaps"}, "believed_payload"),
        ({"accel": -1.0}, "accel"),
    ],
)
def test_bad_fields_are_refused_when_the_config_is_made(changes: dict[str, Any], arg: str) -> None:
    """Each check that needs no simulation runs when the config is built."""
    with pytest.raises(InputError) as caught:
        RunConfig(**changes)
    assert caught.value.arg in (arg, "mass_kg")


def test_the_polymorphic_fields_are_kept_in_one_form() -> None:
    """A b6 number and a name become a Tool; a mass a Payload; "none" and None no load."""
    assert isinstance(RunConfig(tool=0.115).tool, kr5sim.Tool)
    assert RunConfig(tool=0.115).tool.frame6[2, 3] == pytest.approx(0.115)  # type: ignore[union-attr]
    assert RunConfig(tool="torch").tool.name == "torch"  # type: ignore[union-attr]
    loaded = RunConfig(payload=2.0, payload_com_mm=(0, 0, 50))
    assert isinstance(loaded.payload, kr5sim.sim.Payload) and loaded.payload.com[2] == pytest.approx(0.05)
    assert RunConfig(payload=None).payload == RunConfig(payload="none").payload == "none"
    assert RunConfig().payload == "task" and RunConfig(believed_payload="none").believed_payload is None


def test_replace_keeps_a_payload_given_as_a_mass_with_its_centre() -> None:
    """A config whose payload is a mass at a centre of mass can be replaced: untouched, the load is the
    same; with a new centre, the load moves."""
    config = RunConfig(payload=2.0, payload_com_mm=(0.0, 0.0, 50.0))
    same = config.replace(planner="jacobian")
    assert same.planner == "jacobian" and same.payload == config.payload
    moved = config.replace(payload_com_mm=(0.0, 0.0, 80.0))
    assert moved.payload.mass == 2.0 and moved.payload.com == pytest.approx((0.0, 0.0, 0.08))
    with pytest.raises(InputError, match="give its mass too"):
        RunConfig(payload_com_mm=(0.0, 0.0, 50.0))


def test_simulate_takes_one_options_value() -> None:
    """simulate(plan, options) takes at most four parameters; its keywords override the options."""
    assert len(inspect.signature(kr5sim.simulate).parameters) <= 4
    with pytest.raises(InputError, match="no option 'speed'"):
        kr5sim.sim.SimOptions().replace(speed=1.0)


def test_a_run_refuses_an_unknown_option() -> None:
    """run(**fields) names an unknown field and lists the known ones."""
    with pytest.raises(InputError, match="no option 'sped'"):
        kr5sim.run(sped=1.0)


@pytest.mark.parametrize("command", ["info", "fk", "ik", "plan", "run", "paper", "sweep", "compare", "view"])
def test_every_command_prints_its_help(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """`kr5sim COMMAND --help` prints its usage and exits 0 (the derived flags' groups are whole)."""
    assert main([command, "--help"]) == 0
    assert f"usage: kr5sim {command}" in capsys.readouterr().out
