"""Input files read with bounds: a task file, a sweep spec and a tool file must be regular files
(a FIFO, a device or a folder is refused without blocking), at most a size, nested at most a depth;
any TOML document, however odd or deep, is read or refused with an InputError, never a crash."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import kr5sim
from kr5sim import KR5, InputError, Kr5simError, files
from kr5sim.app.sweep import spec as sweep_spec
from kr5sim.kinematics import tool as tool_module
from kr5sim.planning import parse_task, toml_reader

SETTINGS = settings(
    max_examples=int(os.environ.get("KR5SIM_PROPERTY_EXAMPLES", "40")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    derandomize=os.environ.get("KR5SIM_PROPERTY_RANDOM") is None,
)
READERS = {  # name -> a function that reads the file as that kind of input
    "task": lambda file: kr5sim.load_path(str(file)),
    "spec": sweep_spec.load_spec,
    "tool": lambda file: KR5(tool=str(file)),
}


def _odd_files(tmp_path: Path) -> dict[str, Path]:
    """A FIFO, a character device and a folder, each with a .toml name where a name can be chosen."""
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    zero = tmp_path / "zero.toml"
    zero.symlink_to("/dev/zero")
    return {"fifo": fifo, "device": zero, "folder": folder}


@pytest.mark.parametrize("kind", READERS)
def test_a_fifo_a_device_or_a_folder_is_refused_without_blocking(tmp_path: Path, kind: str) -> None:
    """A FIFO with no writer, /dev/zero and a folder given as a task, spec or tool file are InputErrors
    that say it must be a regular file (they used to hang or fill the memory)."""
    for name, file in _odd_files(tmp_path).items():
        with pytest.raises(InputError, match="regular file") as caught:
            READERS[kind](file)
        assert str(file) in str(caught.value) or str(file.resolve()) in str(caught.value), name


@pytest.mark.parametrize("kind", READERS)
def test_a_file_over_the_size_limit_is_refused_with_the_limit(tmp_path: Path, kind: str) -> None:
    """A file one byte over its kind's limit is refused naming the limit; it is not parsed."""
    limit = {
        "task": toml_reader.MAX_FILE_BYTES,
        "spec": toml_reader.MAX_FILE_BYTES,
        "tool": tool_module.MAX_TOOL_FILE_BYTES,
    }[kind]
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (limit + 1))  # one comment: valid TOML, were it read
    with pytest.raises(InputError, match=f"more than {limit:,} bytes"):
        READERS[kind](big)


DEEP = {
    "arrays within the parser's reach": "x = " + "[" * 40 + "]" * 40 + "\n",
    "arrays beyond the parser's recursion": "x = " + "[" * 3000 + "]" * 3000 + "\n",
    "inline tables": "x = " + "{a = " * 40 + "1" + "}" * 40 + "\n",
    "dotted table headers": "[" + ".".join(["a"] * 400) + "]\nb = 1\n",
}


@pytest.mark.parametrize("kind", READERS)
@pytest.mark.parametrize("text", DEEP.values(), ids=DEEP)
def test_deeply_nested_toml_is_an_input_error(tmp_path: Path, kind: str, text: str) -> None:
    """Tables and arrays nested past the limit (or past Python's recursion) are refused as nested too
    deeply, in a task file, a sweep spec and a tool file alike."""
    file = tmp_path / "deep.toml"
    file.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match="nested too deeply"):
        READERS[kind](file)


def test_the_depth_is_measured_without_recursion() -> None:
    """`nesting` counts 100,000 nested lists (far past the recursion limit) and stops at the limit."""
    value: Any = []
    for _ in range(100_000):
        value = [value]
    assert files.nesting(value) == toml_reader.MAX_DEPTH + 1
    assert files.nesting({"a": [1, {"b": 2}]}) == 3 and files.nesting(5) == 0


def test_a_task_dict_nested_too_deeply_is_refused_by_parse_task() -> None:
    """`parse_task` checks a dict given in Python too: 10,000 levels deep is an InputError."""
    value: Any = 1
    for _ in range(10_000):
        value = {"a": value}
    with pytest.raises(InputError, match="nested too deeply"):
        parse_task({"start": value, "moves": [{}]})


# Random TOML documents: values of any shape, under the keys each kind of file knows (and others).
NUMBERS = st.one_of(st.sampled_from([0.0, -1.0, 1e-300, 1e308, math.inf, -math.inf, math.nan]), st.floats())
WORDS = st.text(st.characters(blacklist_categories=["Cs"]), max_size=10)
SCALARS = st.one_of(
    st.booleans(),
    st.integers(-(10**20), 10**20),
    NUMBERS,
    WORDS,
    st.sampled_from(["line", "circle", "ptp", "a.py:B", "x.toml", "analytic", "random_lines"]),
)
VALUES = st.recursive(
    SCALARS,
    lambda children: st.one_of(st.lists(children, max_size=6), st.dictionaries(WORDS, children, max_size=4)),
    max_leaves=20,
)
COUNTS = st.one_of(st.integers(-2, 3), st.sampled_from([10**12, 10**30, 1.5, "3", True]))


def toml(value: Any) -> str:
    """A value as TOML text (an inline table for a dict)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return (
            "nan"
            if math.isnan(value)
            else ("inf" if value == math.inf else "-inf" if value == -math.inf else repr(value))
        )
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k, ensure_ascii=False)} = {toml(v)}" for k, v in value.items()) + "}"


def document(top: dict[str, Any], sections: list[tuple[str, dict[str, Any]]], depth: int) -> str:
    """TOML text: top-level keys, then [[name]] tables, then a value nested `depth` arrays deep."""
    lines = [f"{json.dumps(k, ensure_ascii=False)} = {toml(v)}" for k, v in top.items()]
    for name, table in sections:
        lines += [
            f"[[{name}]]",
            *(f"{json.dumps(k, ensure_ascii=False)} = {toml(v)}" for k, v in table.items()),
        ]
    if depth:
        lines.append("[deep]\nx = " + "[" * depth + "]" * depth)
    return "\n".join(lines) + "\n"


def keyed(keys: list[str]) -> st.SearchStrategy[dict[str, Any]]:
    return st.dictionaries(st.one_of(st.sampled_from(keys), WORDS), VALUES, max_size=6)


TASK_KEYS = [
    "name",
    "speed",
    "accel",
    "angles",
    "euler",
    "start",
    "poses",
    "base",
    "tool",
    "payload",
    "obstacles",
    "override",
]
MOVE_KEYS = ["type", "to", "center", "radius", "normal", "sweep", "orientation", "joints", "axes", "branch"]
PATH_KEYS = ["builtin", "task", "box", "length", "radius", "tilt_deg", "margin_deg"]
DEPTHS = st.sampled_from([0, 0, 0, 5, 40, 2000])


def _only_kr5sim_errors(read: Any, file: Path, only_input: bool) -> None:
    """`read(file)` returns or raises a one-line Kr5simError (an InputError if `only_input`)."""
    try:
        read(file)
    except Kr5simError as exc:
        assert not only_input or isinstance(exc, InputError), repr(exc)
        assert str(exc).strip() and "\n" not in str(exc).strip()


@SETTINGS
@given(top=keyed(TASK_KEYS), moves=st.lists(keyed(MOVE_KEYS), max_size=3), depth=DEPTHS)
def test_any_task_file_is_a_path_or_a_kr5sim_error(
    tmp_path: Path, top: dict[str, Any], moves: list[dict[str, Any]], depth: int
) -> None:
    """A task file of any shape and depth is a path or a Kr5simError (a PTP move may be unreachable)."""
    file = tmp_path / "task.toml"
    file.write_text(document(top, [("moves", m) for m in moves], depth), encoding="utf-8")
    _only_kr5sim_errors(READERS["task"], file, only_input=False)


@SETTINGS
@given(
    top=keyed(["name", "seed", "axes", "fixed"]),
    paths=st.lists(
        st.tuples(keyed(PATH_KEYS), st.sampled_from(["random_lines", "limit_lines", "x", ""]), COUNTS),
        max_size=2,
    ),
    methods=st.lists(keyed(list(sweep_spec.AXES)), max_size=2),
    depth=DEPTHS,
)
def test_any_sweep_spec_is_a_spec_or_an_input_error(
    tmp_path: Path, top: dict[str, Any], paths: list[Any], methods: list[dict[str, Any]], depth: int
) -> None:
    """A sweep spec of any shape and depth (generators with any count among them) loads or is an
    InputError."""
    sections = [("paths", {**table, **({"generator": g, "count": c} if g else {})}) for table, g, c in paths]
    file = tmp_path / "spec.toml"
    file.write_text(document(top, sections + [("methods", m) for m in methods], depth), encoding="utf-8")
    _only_kr5sim_errors(READERS["spec"], file, only_input=True)


@SETTINGS
@given(table=keyed(["name", "description", "b6_m", "xyz_mm", "abc_deg"]), depth=DEPTHS)
def test_any_tool_file_is_a_tool_or_an_input_error(tmp_path: Path, table: dict[str, Any], depth: int) -> None:
    """A tool file with any [tool] table and any depth is a tool or an InputError."""
    file = tmp_path / "tool.toml"
    file.write_text(document({"tool": table}, [], depth), encoding="utf-8")
    _only_kr5sim_errors(READERS["tool"], file, only_input=True)


def test_a_plant_file_that_is_a_fifo_or_a_device_is_refused_without_blocking(tmp_path: Path) -> None:
    """A plant file is read by the same bounded reader: a FIFO or /dev/zero is refused, not read."""
    from kr5sim.sim import load_plant

    odd = _odd_files(tmp_path)
    for name in ("fifo", "device"):
        with pytest.raises(InputError, match="regular file"):
            load_plant(str(odd[name]))
