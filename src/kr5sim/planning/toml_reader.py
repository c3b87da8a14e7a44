"""Typed reading of TOML tables for task files: numbers and vectors, with errors that name the file
and the key. Files are read by `kr5sim.files.read_toml` (regular files only, at most `MAX_FILE_BYTES`,
nested at most `MAX_DEPTH` deep), the one bounded reader of input files."""

from __future__ import annotations

from typing import Any

import numpy as np

from kr5sim.errors import InputError
from kr5sim.files import MAX_INPUT_BYTES, MAX_INPUT_DEPTH

MAX_FILE_BYTES = MAX_INPUT_BYTES  # [bytes] a task file larger than this is refused
MAX_DEPTH = MAX_INPUT_DEPTH  # tables and arrays nested deeper than this in a task file are refused


class Reader:
    """Typed access to one TOML table, with errors that name the file and the key."""

    def __init__(self, table: dict[str, Any], where: str, known: set[str]) -> None:
        self.table, self.where = table, where
        unknown = sorted(set(table) - known)
        if unknown:
            raise InputError(f"{where}: unknown key {unknown[0]!r} (known keys: {', '.join(sorted(known))})")

    def has(self, key: str) -> bool:
        return key in self.table

    def number(self, key: str, default: float | None = None, positive: bool = False) -> float:
        if key not in self.table:
            if default is None:
                raise InputError(f"{self.where}: missing key {key!r}")
            return default
        value = self.table[key]
        number = finite_float(value)
        if number is None:
            raise InputError(f"{self.where}.{key}: must be a number, got {short(value)} (finite, in range)")
        if positive and number <= 0:
            raise InputError(f"{self.where}.{key}: must be > 0, got {value!r}")
        return number

    def vector(self, key: str, size: int) -> np.ndarray:
        if key not in self.table:
            raise InputError(f"{self.where}: missing key {key!r}")
        return numbers(self.table[key], size, f"{self.where}.{key}")


def finite_float(value: Any) -> float | None:
    """A TOML number as a finite float, or None (bools, strings, NaN, inf, integers beyond float)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if np.isfinite(number) else None


def short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def numbers(value: Any, size: int, where: str) -> np.ndarray:
    out = [finite_float(v) for v in value] if isinstance(value, list) else []
    if len(out) != size or any(v is None for v in out):
        raise InputError(f"{where}: must be a list of {size} numbers, got {short(value)} (finite, in range)")
    return np.array(out, dtype=np.float64)
