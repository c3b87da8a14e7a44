"""The processes kr5sim starts end with it: a child that dies with its parent (Linux's
PR_SET_PDEATHSIG, else a thread watching the parent's pid), a subreaper that keeps the orphans below
it, and the processes below a pid (to end them all). Standard library only."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # prctl(2): the signal this process gets when its parent dies
PR_SET_CHILD_SUBREAPER = 36  # prctl(2): orphans below this process become its children, not init's
POLL_S = 1.0  # [s] how often the watching thread (no prctl) looks for the parent


def _prctl(option: int, value: int) -> bool:
    """Linux's prctl(option, value); False where there is none or it fails."""
    if not sys.platform.startswith("linux"):
        return False
    with contextlib.suppress(OSError, AttributeError):
        return bool(ctypes.CDLL(None, use_errno=True).prctl(option, value, 0, 0, 0) == 0)
    return False


def die_with_parent(parent: int, signum: int = signal.SIGKILL, watch: bool = False) -> bool:
    """Have the kernel send this process `signum` when its parent `parent` (a pid) ends; with `watch`,
    where that cannot be armed, a daemon thread ends the process when the parent is gone (polled every
    `POLL_S`). Returns whether the parent still runs (it may have ended before this was armed)."""
    if not _prctl(PR_SET_PDEATHSIG, int(signum)) and watch:

        def wait_for_the_parent() -> None:
            while os.getppid() == parent:
                time.sleep(POLL_S)
            os._exit(1)

        threading.Thread(target=wait_for_the_parent, name="kr5sim-parent-watch", daemon=True).start()
    return os.getppid() == parent


def become_subreaper() -> bool:
    """Orphans below this process become its children (Linux), so `descendants` still finds them."""
    return _prctl(PR_SET_CHILD_SUBREAPER, 1)


def descendants(pid: int) -> list[int]:
    """The processes below `pid` (children, theirs ...), from Linux's /proc (elsewhere: none)."""
    children: dict[int, list[int]] = {}
    with contextlib.suppress(OSError):
        for name in os.listdir("/proc"):
            if not name.isdigit():
                continue
            try:
                with open(f"/proc/{name}/stat", "rb") as stat:
                    text = stat.read()
            except OSError:  # it has just ended
                continue
            parent = int(text[text.rindex(b")") + 2 :].split()[1])  # after "pid (name) state"
            children.setdefault(parent, []).append(int(name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found
