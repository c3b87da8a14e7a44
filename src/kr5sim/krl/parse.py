"""Reading KRL files with the package's lark grammar (krl.lark): a parse tree per file, and a parse
error as a kr5sim `InputError` naming the file, line, column and statement."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from lark import Lark, Tree, UnexpectedInput

from kr5sim.errors import InputError

MAX_FILE_BYTES = 4_000_000  # a .src/.dat larger than this is refused before it is read
GRAMMAR = Path(__file__).with_name("krl.lark")


@functools.cache
def parser() -> Lark:
    """The LALR parser of krl.lark (built once)."""
    return Lark(
        GRAMMAR.read_text(encoding="utf-8"),
        parser="lalr",
        propagate_positions=True,
        maybe_placeholders=True,
    )


def read_text(path: Path, what: str) -> str:
    """The text of a KRL file (KUKA writes them in Windows-1252; UTF-8 is read too)."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if not path.is_file():
        raise InputError(f"{what} {path} is not a regular file")
    if size > MAX_FILE_BYTES:
        raise InputError(f"{what} {path} is {size:,} bytes, more than {MAX_FILE_BYTES:,}")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("cp1252", errors="replace")
    return text.replace("\r\n", "\n").replace("\r", "\n")


def statement_at(text: str, line: int) -> str:
    """The source line `line` (1-based) of `text`, stripped."""
    lines = text.split("\n")
    return lines[line - 1].strip() if 0 < line <= len(lines) else ""


def parse(text: str, where: str) -> Tree[Any]:
    """The parse tree of a KRL file's text; InputError naming file, line, column and statement for
    anything outside the grammar."""
    try:
        return parser().parse(text + "\n")
    except UnexpectedInput as exc:
        line, column = int(exc.line), int(exc.column)
        statement = statement_at(text, line)
        if getattr(getattr(exc, "token", None), "type", None) == "$END":
            raise InputError(
                f"{where} line {line}: the file ends before END (or ENDDAT, ENDIF, ENDFOR, ...) closes"
                f" what is open; the last statement is {statement!r}"
            ) from None
        got = getattr(getattr(exc, "token", None), "value", None)
        detail = f" at {got!r}" if isinstance(got, str) and got.strip() else ""
        raise InputError(
            f"{where} line {line}, column {column}: {statement!r} is outside the KRL subset kr5sim"
            f" runs{detail} (see 'The subset' in docs/guide/krl.md)"
        ) from None
