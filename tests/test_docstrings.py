"""The API reference's docstrings: every public name is on a page of docs/api, and every parameter of
every public function, method and constructor there is named in its docstring's Args (Google style,
as mkdocstrings renders them), with no Args entry for a parameter that does not exist.

The names are those of the pages' `::: path` directives; the parser is this file's own (a few lines),
so the check runs where griffe is not installed too (the oldest-versions suite)."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

API = Path(__file__).resolve().parents[1] / "docs" / "api"
PACKAGES = (
    "kr5sim",
    "kr5sim.kinematics",
    "kr5sim.geometry",
    "kr5sim.planning",
    "kr5sim.sim",
    "kr5sim.experiment",
    "kr5sim.krl",
    "kr5sim.viz",
    "kr5sim.app",
    "kr5sim.testing",
    "kr5sim.errors",
)
FIXTURES = "kr5sim.testing.plugin"  # pytest fixtures: their parameters are other fixtures, not arguments
SECTIONS = ("Args", "Attributes", "Returns", "Raises", "Yields", "Example", "Examples", "Note", "Notes")
ENTRY = re.compile(r"(\w+)\s*(?:\([^)]*\))?:(?:\s|$)")


def directives() -> list[str]:
    """The dotted paths of the `::: path` directives of every page of docs/api, and of the names it
    describes in prose under a heading of their own (### `kr5sim.x.NAME`: what griffe cannot read)."""
    found = re.compile(r"^(?:::: (\S+)|#+ `(kr5sim[\w.]*)`$)", re.M)
    return [a or b for page in sorted(API.glob("*.md")) for a, b in found.findall(page.read_text())]


def resolve(path: str) -> Any:
    """The object at a dotted path: attributes from the top package down (a package's name wins over
    its module of that name, as users see it), else the longest importable module, then attributes."""
    parts = path.split(".")
    obj: Any = importlib.import_module(parts[0])
    try:
        for n, part in enumerate(parts[1:], start=2):
            obj = getattr(obj, part) if hasattr(obj, part) else importlib.import_module(".".join(parts[:n]))
        return obj
    except (AttributeError, ImportError):
        pass
    for n in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:n]))
        except ImportError:
            continue
        for part in parts[n:]:
            obj = getattr(obj, part)
        return obj
    raise ImportError(path)


def sections(doc: str | None) -> dict[str, dict[str, str]]:
    """A Google-style docstring's sections: {"Args": {name: text}, "Attributes": ...}; entries are the
    lines indented one level under a section's header."""
    found: dict[str, dict[str, str]] = {}
    current: dict[str, str] | None = None
    header_indent = entry_indent = 0
    name = ""
    for line in inspect.cleandoc(doc or "").splitlines():
        indent = len(line) - len(line.lstrip())
        text = line.strip()
        if text.endswith(":") and text[:-1] in SECTIONS:
            current, header_indent, entry_indent = found.setdefault(text[:-1], {}), indent, 0
            continue
        if current is None or not text:
            continue
        if indent <= header_indent:
            current = None
            continue
        entry_indent = entry_indent or indent
        match = ENTRY.match(text)
        if indent == entry_indent and match:
            name = match.group(1)
            current[name] = text[match.end() :]
        elif name in current:
            current[name] += " " + text
    return found


def parameters(func: Callable[..., Any]) -> list[str]:
    """The parameters a caller names: all but *args/**kwargs and a method's self or cls."""
    try:
        signature = inspect.signature(func)
    except (TypeError, ValueError):  # a builtin without a signature
        return []
    skip = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    names = [p.name for p in signature.parameters.values() if p.kind not in skip]
    method = inspect.isfunction(func) and "." in func.__qualname__  # a module function's qualname has no "."
    return names[1:] if method and names[:1] in (["self"], ["cls"]) else names


def callables(path: str, obj: Any) -> Iterator[tuple[str, Callable[..., Any], dict[str, str], bool]]:
    """(name, callable, its documented parameters, whether Args names only parameters) for a function,
    or for a class: its constructor (where the class defines it, or its dataclass fields, which its
    Attributes may document) and its public methods and `__call__`."""
    if inspect.isfunction(obj):
        yield path, obj, sections(obj.__doc__).get("Args", {}), True
        return
    if not inspect.isclass(obj):
        return
    own = vars(obj)
    if "__init__" in own or dataclasses.is_dataclass(obj):
        found = sections(obj.__doc__)
        init = sections(own["__init__"].__doc__ if "__init__" in own else None)
        documented = {**found.get("Attributes", {}), **found.get("Args", {}), **init.get("Args", {})}
        yield path, obj, documented, not dataclasses.is_dataclass(obj) and "Attributes" not in found
    for name, member in own.items():
        if name.startswith("_") and name != "__call__":
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if inspect.isfunction(member):
            yield f"{path}.{name}", member, sections(member.__doc__).get("Args", {}), True


def documented() -> list[tuple[str, Callable[..., Any], dict[str, str], bool]]:
    """Every public function, method and constructor of the pages, once each."""
    seen: set[int] = set()
    found = []
    for path in directives():
        if path.startswith(FIXTURES):
            continue
        for name, func, args, strict in callables(path, resolve(path)):
            if id(func) not in seen and parameters(func):
                seen.add(id(func))
                found.append((name, func, args, strict))
    return found


CALLABLES = documented()


def test_every_public_name_is_on_a_page() -> None:
    """Each name of each package's `__all__` (but its subpackages) is on a page, and each function or
    class on one page only (at the path users import it from)."""
    on_pages = directives()
    shown = [resolve(p) for p in on_pages]
    ids = [id(obj) for obj in shown]  # by identity: `==` on arrays is no answer
    twice = [p for p, obj in zip(on_pages, shown, strict=True) if callable(obj) and ids.count(id(obj)) > 1]
    assert not twice, f"documented at more than one path: {twice}"
    missing = []
    for package in PACKAGES:
        module = importlib.import_module(package)
        defined = [n for n, v in vars(module).items() if getattr(v, "__module__", "") == package]
        for name in getattr(module, "__all__", [n for n in defined if not n.startswith("_")]):
            value = getattr(module, name)
            if not inspect.ismodule(value) and not any(obj is value for obj in shown):
                missing.append(f"{package}.{name}")
    assert not missing, f"not on any page of docs/api: {missing}"


def test_the_pages_cover_the_api() -> None:
    """The walk finds the public functions and methods (a broken walk would check nothing)."""
    names = {name for name, *_ in CALLABLES}
    assert {"kr5sim.run", "kr5sim.KR5.ik", "kr5sim.simulate", "kr5sim.RunConfig"} <= names
    assert len(CALLABLES) > 150


@pytest.mark.parametrize(("name", "func", "args", "strict"), CALLABLES, ids=[c[0] for c in CALLABLES])
def test_every_parameter_is_documented(
    name: str, func: Callable[..., Any], args: dict[str, str], strict: bool
) -> None:
    """Every parameter of the signature has an Args entry, and every Args entry is a parameter."""
    params = parameters(func)
    missing = [p for p in params if p not in args]
    assert not missing, f"{name}: parameters not in its docstring's Args: {missing}"
    if strict:
        extra = [a for a in args if a not in params]
        assert not extra, f"{name}: Args names what is not a parameter: {extra}"


def test_the_parser_reads_google_sections() -> None:
    """The parser finds Args entries, their continuation lines, and stops at the next section."""
    doc = """Summary.

    Args:
        x: first [m]
            still x
        y (int): second

    Returns:
        z: not an argument
    """
    found = sections(doc)
    assert found["Args"] == {"x": "first [m] still x", "y": "second"}
    assert list(found["Returns"]) == ["z"]


def test_run_config_documents_each_field_with_its_help_and_unit() -> None:
    """RunConfig's Attributes give each field its flag's help text (with its unit) and nothing else."""
    from kr5sim.experiment import RunConfig, config_options

    attributes = sections(RunConfig.__doc__)["Attributes"]
    fields = config_options()
    assert list(attributes) == list(fields)
    for name, (_, option) in fields.items():
        assert not option.unit or f"[{option.unit}]" in attributes[name], name
        assert option.flag is None or f"`{option.flag}" in attributes[name], name
