"""Files in and out. In: `read_bytes` / `read_toml`, the one bounded reader of input files (task files,
sweep specs, tool and plant files, controllers): regular files only (a FIFO or device is refused
without blocking), at most `MAX_INPUT_BYTES`, TOML nested at most `MAX_INPUT_DEPTH` deep.

Out: atomic file output: write to temporary files beside the targets, check them, then rename them into
place, one file or a set of files at once.

A crash or an error half-way leaves the old files (or none), never a half-written one. Temporary names
are `.<name>.kr5sim-<pid>-<random>.tmp<suffix>`: a later write of the same target removes the ones
whose process is gone (left by a SIGKILL). A set is renamed while holding an exclusive lock on its
folder, so two writers of the same set never leave a mix of both.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import os
import re
import signal
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from kr5sim.checks import file_name
from kr5sim.errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib  # type: ignore[import-not-found,no-redef,unused-ignore]

MAX_INPUT_BYTES = 4 * 2**20  # [bytes] an input file larger than this is refused (`read_bytes`)
MAX_INPUT_DEPTH = 32  # TOML tables and arrays nested deeper than this are refused (`check_depth`)
TAG = "kr5sim"
_TEMP = re.compile(rf"^\.(?P<name>.+)\.{TAG}-(?P<pid>\d+)-[^.]+\.tmp")

Check = Callable[[Path], None]  # raises if the temporary file is not what it should be
SAFE_NAME_LENGTH = 100  # the longest name `safe_name` returns (file systems allow 255 bytes)


def read_bytes(file: str | Path, what: str, limit: int = MAX_INPUT_BYTES, arg: str | None = None) -> bytes:
    """The bytes of the regular file `file` (not a folder, FIFO or device: opened without blocking),
    at most `limit` of them; else an InputError naming `what` ("the task file", say), the file and
    `arg` (the argument that gave it), if any."""
    try:
        fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK)
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        reason = getattr(exc, "strerror", None) or exc
        raise InputError(f"{file}: cannot read {what} ({reason})", arg=arg) from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputError(f"{file}: {what} must be a regular file, not a folder, pipe or device", arg=arg)
        with os.fdopen(os.dup(fd), "rb") as handle:
            data = handle.read(limit + 1)
    finally:
        os.close(fd)
    if len(data) > limit:
        raise InputError(f"{file}: {what} has more than {limit:,} bytes, the limit for such files", arg=arg)
    return data


def nesting(value: Any, stop_at: int = MAX_INPUT_DEPTH) -> int:
    """How deeply tables (dicts) and arrays (lists) nest in `value` (0: neither), without recursion;
    the count stops a level past `stop_at`."""
    deepest, todo = 0, [(value, 0)]
    while todo:
        item, depth = todo.pop()
        if isinstance(item, dict | list):
            deepest = max(deepest, depth + 1)
            if deepest > stop_at:
                return deepest
            todo.extend((v, depth + 1) for v in (item.values() if isinstance(item, dict) else item))
    return deepest


def check_depth(data: Any, where: str, limit: int = MAX_INPUT_DEPTH, arg: str | None = None) -> None:
    """InputError where `data` nests tables and arrays more than `limit` deep."""
    if nesting(data, limit) > limit:
        raise InputError(
            f"{where}: nested too deeply (tables and arrays more than {limit} levels deep)", arg=arg
        )


def parse_toml(
    raw: bytes, file: str | Path, what: str, depth: int = MAX_INPUT_DEPTH, arg: str | None = None
) -> dict[str, Any]:
    """The TOML document in the bytes `raw` of `file` (UTF-8 with or without a BOM), nested at most
    `depth` deep (`check_depth`); InputErrors name the file and `what` it is."""
    try:
        data: dict[str, Any] = tomllib.loads(raw.decode("utf-8-sig"))  # -sig: a BOM is not TOML's
    except RecursionError:
        raise InputError(
            f"{file}: nested too deeply to be {what} (at most {depth} levels)", arg=arg
        ) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{file}: not valid TOML: {exc}", arg=arg) from None
    check_depth(data, str(file), depth, arg)
    return data


def read_toml(
    file: str | Path,
    what: str,
    limit: int = MAX_INPUT_BYTES,
    depth: int = MAX_INPUT_DEPTH,
    arg: str | None = None,
) -> dict[str, Any]:
    """The TOML document in `file` (`read_bytes`, then `parse_toml`)."""
    return parse_toml(read_bytes(file, what, limit, arg), file, what, depth, arg)


def check_folder(target: Path, arg: str) -> None:
    """InputError unless `target` can become a file: its nearest existing ancestor is a writable folder
    and it is not itself something else (a device such as /dev/null, a socket)."""
    if target.exists() and not target.is_file():
        raise InputError("exists and is not a regular file; give a file name", arg=arg, value=str(target))
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder", arg=arg, value=str(target))
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"the folder {folder} is not writable", arg=arg, value=str(target))


def check_output(target: str | Path, suffix: str, arg: str) -> Path:
    """The output file `target`, if its name ends in `suffix` (".png") and it can become a file
    (`check_folder`), else InputError naming `arg`."""
    path = Path(file_name(target, arg))
    if path.suffix.lower() != suffix:
        raise InputError(f"the file name must end in {suffix}", arg=arg, value=str(target))
    if path.is_dir():
        raise InputError("is a folder; give a file name", arg=arg, value=str(target))
    check_folder(path, arg)
    return path


def safe_name(text: object, max_length: int = SAFE_NAME_LENGTH) -> str:
    """A file name (no folder) from user data: a task's name, a label, a controller, a test's node id.

    ASCII letters, digits, "-" and "." are kept; every run of other characters (path separators,
    spaces, NUL, non-ASCII, "_" itself) becomes one "_"; leading dots and underscores at either end
    are dropped, so the name is never "..", hidden or empty ("unnamed"). A name longer than
    `max_length` is cut and ends in 8 hex digits of the whole text's SHA-1, and so does the name of a
    text that had other characters than those and "_", so two texts that differ give two names.

    Args:
        text: the user data (its `str`)
        max_length: the longest name returned [characters]
    """
    raw = str(text)
    name = re.sub(r"[^A-Za-z0-9.-]+", "_", raw).strip("_").lstrip(".")
    digest = hashlib.sha1(raw.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    if len(name) > max_length:
        name = name[: max_length - 9] + "_" + digest
    elif name != raw.strip("_") and re.search(r"[^A-Za-z0-9._-]", raw):
        name = (name or "unnamed")[: max_length - 9] + "_" + digest  # "a b" and "a/b" stay apart
    return name or "unnamed"


def inside(folder: Path, name: str, arg: str) -> Path:
    """folder / name, checked to be a file directly in `folder` (InputError otherwise): `name` should
    come from `safe_name`."""
    target = folder / name
    if target.resolve().parent != folder.resolve():
        raise InputError(f"the file name {name!r} leaves the folder {folder}", arg=arg, value=name)
    return target


def _named(exc: OSError, target: Path) -> OSError:
    """The same error, naming the file the user asked for rather than a temporary one."""
    return OSError(exc.errno, exc.strerror, str(target))


def remove_stale_temporaries(target: Path) -> list[Path]:
    """Remove temporary files of `target` left by processes that no longer run; returns them."""
    removed: list[Path] = []
    try:
        entries = list(target.parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        match = _TEMP.match(entry.name)
        if match and match["name"] == target.name and not _alive(int(match["pid"])):
            with contextlib.suppress(OSError):
                entry.unlink()
                removed.append(entry)
    return removed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _temporary(target: Path) -> Path:
    """A new empty temporary file beside `target`, keeping its suffix (writers pick formats by it)."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(target)
        fd, name = tempfile.mkstemp(
            prefix=f".{target.name}.{TAG}-{os.getpid()}-", suffix=f".tmp{target.suffix}", dir=target.parent
        )
    except OSError as exc:
        raise _named(exc, target) from None
    os.close(fd)
    return Path(name)


@contextmanager
def _lock(folder: Path) -> Iterator[None]:
    """An exclusive advisory lock on a folder (flock on the folder itself: no lock file is left)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


_STOP = [False]  # a termination signal arrived (`request_stop`): no set is committed from then on


def request_stop(stop: bool = True) -> None:
    """From a signal handler: commit nothing more (an interrupt raised inside a callback, where Python
    ignores it, must still not let a half-finished output land); False clears it."""
    _STOP[0] = bool(stop)


def stop_requested() -> bool:
    """Whether `request_stop` was called (and not cleared)."""
    return _STOP[0]


_HELD = ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")  # the signals that end a command (handled after)


@contextmanager
def _signals_held() -> Iterator[None]:
    """Hold the interrupting signals back for the block (they are delivered after it), where the
    platform can (POSIX)."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = {getattr(signal, name) for name in _HELD if hasattr(signal, name)}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class StagedSet:
    """Temporary files for a set of targets, to be written and then renamed into place together.

    Use it as a context manager: leaving it without `commit` (an error, an interrupt) removes the
    temporaries and leaves the targets as they were. A write to a temporary file that fails names
    its target, not the temporary file.
    """

    def __init__(self, targets: Sequence[str | Path]) -> None:
        self.targets = [Path(t) for t in targets]
        self.temps: list[Path] = []
        try:
            with _signals_held():  # a signal between a file's creation and its listing would leak it
                for target in self.targets:
                    self.temps.append(_temporary(target))
        except BaseException:
            self.discard()
            raise

    def __enter__(self) -> StagedSet:
        return self

    def __exit__(self, kind: object, exc: BaseException | None, tb: object) -> None:
        by_temp = {str(t): p for t, p in zip(self.temps, self.targets, strict=False)}
        self.discard()
        if isinstance(exc, OSError) and str(exc.filename) in by_temp:
            raise _named(exc, by_temp[str(exc.filename)]) from None

    def commit(
        self, checks: Sequence[Check | None] = (), targets: Sequence[Path] | None = None
    ) -> list[Path]:
        """Check each temporary file (`checks[i](tmp)`, if given), then rename all onto the targets
        (or onto `targets`, other names in the same folders) under the folder's lock; returns them."""
        if _STOP[0]:
            raise KeyboardInterrupt  # the signal's own exception may have been swallowed
        final = self.targets if targets is None else [Path(t) for t in targets]
        for k, (tmp, path) in enumerate(zip(self.temps, final, strict=True)):
            check = checks[k] if k < len(checks) else None
            try:
                os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual mode
                if check is not None:
                    check(tmp)
            except OSError as exc:
                raise _named(exc, path) from None
        for path in final:  # before any rename: a set is replaced whole or not at all
            if path.exists() and not path.is_file():
                raise OSError(
                    errno.EISDIR if path.is_dir() else errno.EEXIST, "in the way (not a file)", str(path)
                )
        with _lock(final[0].parent):
            for tmp, path in zip(self.temps, final, strict=True):
                try:
                    os.replace(tmp, path)
                except OSError as exc:
                    raise _named(exc, path) from None
        self.temps = []
        return final

    def discard(self) -> None:
        """Remove the temporary files that are left."""
        for tmp in self.temps:
            tmp.unlink(missing_ok=True)
        self.temps = []


@contextmanager
def naming(target: str | Path) -> Iterator[None]:
    """Re-raise an OSError (a failed write to an open file names no file) naming `target`."""
    try:
        yield
    except OSError as exc:
        raise _named(exc, Path(target)) from None


@contextmanager
def atomic_path(target: str | Path, check: Check | None = None) -> Iterator[Path]:
    """Yield a temporary path in target's folder; on success (and `check` passing) it replaces
    `target`, else it is removed (see `StagedSet`). The folder is created if missing."""
    with StagedSet([target]) as staged:
        yield staged.temps[0]
        staged.commit([check])


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(target: str | Path, text: str) -> Path:
    """Write `text` (UTF-8) to `target` atomically; returns the target path."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)
