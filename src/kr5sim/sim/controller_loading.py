"""Controllers by name: a built-in (`CONTROLLERS`: `kr5sim.sim.controllers`' and `mink`,
`kr5sim.sim.mink_controller`, which imports the mink library when it is made) or a user's `MODULE:ATTR`,
the module importable from the working directory or given as a file path (`path/to/file.py:ATTR`).

ATTR is a class (instantiated with the keyword options), a function (called with the tick and the
keyword options) or a callable object (no options). A user's `MODULE:ATTR` is imported and made in
its own process, the controller host (`kr5sim.sim.host`), where the platform can fork; a controller
object passed in runs in this process (`kr5sim.sim.host.isolated` hosts it).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import inspect
import os
import sys
from pathlib import Path
from typing import Any

from kr5sim.errors import InputError
from kr5sim.sim import controllers
from kr5sim.sim.controllers import Controller
from kr5sim.sim.host import Hosted, can_host, entering
from kr5sim.sim.mink_controller import Mink

BUILT_IN: dict[str, Any] = {**controllers.BUILT_IN, "mink": Mink}
CONTROLLERS = (*controllers.CONTROLLERS, "mink")
"""The controllers by name: precomputed (the plan's targets), analytic, jacobian, resolved-rate, clik and
mink."""


def load_controller(spec: str | Controller, **options: Any) -> tuple[Controller, str]:
    """The controller `spec` names (or is) with its keyword options, and its name for messages: a
    user's `MODULE:ATTR` in its controller host (imported and made there; InputError if that fails
    or takes longer than `host.setup_budget()`), the built-ins and objects in this process.

    Args:
        spec: a built-in's name (`CONTROLLERS`), `path/to/file.py:ATTR` or `MODULE:ATTR`, or a
            controller (a class, made with the options, or a callable `controller(tick)`)
        **options: the controller's keyword options

    Raises:
        InputError: the controller cannot be found, imported or made.
    """
    if isinstance(spec, str) and spec not in BUILT_IN and ":" in spec and can_host():
        return Hosted(functools.partial(load_in_process, spec, **options), spec).start(), spec
    return load_in_process(spec, **options)


def load_in_process(spec: str | Controller, **options: Any) -> tuple[Controller, str]:
    """`load_controller`, everything in this process (a `Hosted` object as it is)."""
    if isinstance(spec, Hosted):
        if options:
            raise InputError(f"controller {spec.name!r} is an object: it takes no options", arg="controller")
        return spec, spec.name
    if not isinstance(spec, str):
        if not callable(spec):
            raise InputError(
                f"must be a controller's name ({', '.join(CONTROLLERS)}), MODULE:ATTR, path/to/file.py:ATTR"
                f" or a callable, got {spec!r}",
                arg="controller",
            )
        name = getattr(spec, "name", None) or _name_of(spec)
        return _configured(spec, options, name), name
    if spec in BUILT_IN:
        return _configured(BUILT_IN[spec], options, spec), spec
    if ":" not in spec:
        raise InputError(
            f"unknown controller {spec!r}; choose one of {', '.join(CONTROLLERS)}, or MODULE:ATTR"
            " (a module importable from the working directory, or path/to/file.py:ATTR)",
            arg="controller",
        )
    module_name, _, attr = spec.rpartition(":")
    module = _import(module_name, spec)
    if not attr or not hasattr(module, attr):
        raise InputError(f"controller {spec!r}: {module_name} has no attribute {attr!r}", arg="controller")
    entering("__init__")  # in a host: the import is done, the construction starts
    return _configured(getattr(module, attr), options, spec), spec


def _name_of(obj: Any) -> str:
    return getattr(obj, "__qualname__", None) or type(obj).__qualname__


def _import(module_name: str, spec: str) -> Any:
    """The module of a `MODULE:ATTR` spec, from a file path or from the working directory."""
    try:
        if module_name.endswith(".py") or os.sep in module_name or "/" in module_name:
            file = Path(module_name)
            if not file.is_file():
                raise InputError(f"controller {spec!r}: no file {file}", arg="controller")
            unique = hashlib.sha1(str(file.resolve()).encode()).hexdigest()[:12]  # one module per file
            found = importlib.util.spec_from_file_location(f"kr5sim_user_{file.stem}_{unique}", file)
            if found is None or found.loader is None:
                raise InputError(f"controller {spec!r}: {file} is not a Python module", arg="controller")
            module = importlib.util.module_from_spec(found)
            sys.modules[found.name] = module  # a dataclass looks its module up there while it is made
            sys.path.insert(0, str(file.resolve().parent))  # its siblings import as from its folder
            try:
                found.loader.exec_module(module)
            except BaseException:
                del sys.modules[found.name]
                raise
            finally:
                sys.path.remove(str(file.resolve().parent))
            return module
        sys.path.insert(0, os.getcwd())
        try:
            return importlib.import_module(module_name)
        finally:
            sys.path.remove(os.getcwd())
    except (InputError, KeyboardInterrupt):
        raise
    except BaseException as exc:  # the user's module failed to import (SystemExit too): which and why
        raise InputError(
            f"controller {spec!r}: importing {module_name} failed: {type(exc).__name__}: {exc}",
            arg="controller",
        ) from exc


def _configured(target: Any, options: dict[str, Any], name: str) -> Controller:  # noqa: C901  (one refusal per way a controller can be given wrong)
    """A class instantiated with the options, a function with them bound, a callable object as is."""
    if not callable(target):
        raise InputError(f"controller {name!r} is not callable (a class or a function)", arg="controller")
    if inspect.isclass(target):
        try:
            made = target(**options)
        except (InputError, KeyboardInterrupt):
            raise
        except TypeError as exc:
            raise InputError(
                f"controller {name!r} does not take these options: {exc}", arg="controller"
            ) from exc
        except Exception as exc:  # its own check of an option's value
            raise InputError(
                f"controller {name!r} refused its options: {type(exc).__name__}: {exc}", arg="controller"
            ) from exc
        except BaseException as exc:  # SystemExit, GeneratorExit, its own BaseException
            raise InputError(
                f"controller {name!r}: __init__ raised {type(exc).__name__}: {exc}", arg="controller"
            ) from exc
        if not callable(made):
            raise InputError(
                f"controller {name!r}: its instances are not callable (no __call__)", arg="controller"
            )
        return made
    if options:
        if not inspect.isfunction(target):
            raise InputError(f"controller {name!r} is an object: it takes no options", arg="controller")
        unknown = set(options) - set(inspect.signature(target).parameters)
        if unknown and not any(
            p.kind == p.VAR_KEYWORD for p in inspect.signature(target).parameters.values()
        ):
            raise InputError(f"controller {name!r} takes no option {sorted(unknown)[0]!r}", arg="controller")
        return functools.partial(target, **options)
    return target  # type: ignore[no-any-return]
