"""Checks of argument types at the public API, each raising an `InputError` that names the argument."""

from __future__ import annotations

import math
import os
from numbers import Integral, Real
from typing import Any, TypeVar

from kr5sim.errors import InputError

T = TypeVar("T")


def real(value: Any, arg: str, positive: bool = False) -> float:
    """`value` as a finite float (> 0 with `positive`), else InputError."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(f"must be a number, got {type(value).__name__} {value!r}", arg=arg)
    try:
        number = float(value)
    except OverflowError:  # an int beyond float
        raise InputError(f"must be a finite number, got one of {len(str(value))} digits", arg=arg) from None
    if not math.isfinite(number):
        raise InputError(f"must be a finite number, got {number}", arg=arg)
    if positive and number <= 0:
        raise InputError(f"must be > 0, got {number:g}", arg=arg)
    return number


def whole(value: Any, arg: str, minimum: int = 1) -> int:
    """`value` as an int >= `minimum`, else InputError."""
    if isinstance(value, bool) or not isinstance(value, Integral) or int(value) < minimum:
        raise InputError(f"must be a whole number >= {minimum}, got {value!r}", arg=arg)
    return int(value)


def text(value: Any, arg: str, choices: tuple[str, ...]) -> str:
    """`value` if it is one of `choices`, else InputError listing them."""
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"unknown {arg} {value!r}; choose one of {', '.join(choices)}", arg=arg)
    return value


def file_name(value: Any, arg: str) -> str:
    """`value` as a file name (a str or os.PathLike, not empty), else InputError."""
    if not isinstance(value, str | os.PathLike) or not str(value).strip():
        raise InputError(f"must be a file name, got {value!r}", arg=arg)
    return str(value)


def size(value: Any, arg: str = "size") -> tuple[int, int]:
    """`value` as (width, height) in whole pixels, else InputError."""
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise InputError(f"must be (width, height) in pixels, got {value!r}", arg=arg)
    return whole(value[0], arg), whole(value[1], arg)


def instance(value: Any, kind: type[T], arg: str, hint: str = "") -> T:
    """`value` if it is a `kind`, else InputError (with `hint`: where such a value comes from)."""
    if not isinstance(value, kind):
        where = f" ({hint})" if hint else ""
        raise InputError(f"must be a {kind.__name__}{where}, got {type(value).__name__}", arg=arg)
    return value


def one_line(text: object, limit: int) -> str:
    """`text` on one line, at most `limit` characters (cut with an ellipsis)."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."
