"""The documentation's code blocks, read from Markdown, and a runner that executes one page's blocks.

Rules (docs/development.md, "Code blocks are tests"):
- `python` blocks of one page run in document order in one Python process, sharing their names.
- `sh` blocks run with bash (`set -euo pipefail`), with the checkout's `kr5sim` on the PATH.
- `toml` blocks are parsed. A `toml` or `python` block preceded by `<!-- docs: file NAME -->` is
  written to NAME (a python one is then not run but compiled), so the blocks after it can use it.
- A `text` block right after a `python` or `sh` block is that block's printed output: each of its lines
  must appear, in order, in what the block printed, its numbers within a tolerance (`...` matches any
  text; a line of `...` alone marks lines left out, as any line not shown may be). Other `text`
  blocks (usage synopses, file listings) are not run.
- `<!-- docs: skip REASON -->` before a block keeps it from running; the reason says where it runs instead.
- `<!-- docs: needs MODULE -->` before a block runs it only where MODULE (an extra's library) is installed.
- `<!-- docs: slow -->` anywhere on a page marks the page's test `slow`; `<!-- docs: rtol=X -->` before an
  output block sets its relative tolerance (default 0.01).
Every page's blocks run in a fresh temporary folder holding links to the checkout's examples/, models/
and tests/data/.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUNNABLE = ("python", "sh")
KNOWN = (*RUNNABLE, "toml", "text")
DEFAULT_RTOL = 0.01
NUMBER = re.compile(r"[-+]?(?:\d+(?:[.,]\d+)*(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?")
DIRECTIVE = re.compile(r"^<!--\s*docs:\s*(.*?)\s*-->\s*$")


@dataclass
class Block:
    """One fenced code block of a page."""

    page: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    skip: str | None = None
    file: str | None = None
    needs: str | None = None  # a module the block runs only with (an extra's)
    rtol: float = DEFAULT_RTOL
    output: Block | None = None  # the text block that shows what this one prints

    @property
    def where(self) -> str:
        """`page:line` for messages."""
        return f"{self.page.relative_to(ROOT)}:{self.line}"


@dataclass
class Page:
    """A Markdown page's blocks, in order."""

    path: Path
    blocks: list[Block] = field(default_factory=list)
    slow: bool = False


def doc_pages() -> list[Path]:
    """README.md and every page under docs/ (links followed, the model facts page included)."""
    pages = [ROOT / "README.md"]
    for path in sorted((ROOT / "docs").rglob("*.md")):
        if "img" not in path.relative_to(ROOT / "docs").parts:
            pages.append(path)
    return pages


def read_page(path: Path) -> Page:
    """Parse the fenced blocks and docs: directives of one Markdown file."""
    page = Page(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    pending: dict[str, str] = {}
    previous_runnable: Block | None = None
    gap_only_blank = False
    i = 0
    while i < len(lines):
        line = lines[i]
        directive = DIRECTIVE.match(line.strip())
        if directive:
            word, _, rest = directive.group(1).partition(" ")
            if word == "slow":
                page.slow = True
            elif word == "skip":
                pending["skip"] = rest or "no reason given"
            elif word == "file":
                pending["file"] = rest
            elif word == "needs":
                pending["needs"] = rest
            elif word.startswith("rtol="):
                pending["rtol"] = word[5:]
            else:
                raise ValueError(f"{path}:{i + 1}: unknown docs directive {word!r}")
            i += 1
            continue
        fence = re.match(r"^(\s*)(`{3,})(.*)$", line)
        if not fence:
            if line.strip():
                gap_only_blank = False
            i += 1
            continue
        indent, ticks, info = fence.groups()
        lang = info.strip().split()[0] if info.strip() else ""
        body = []
        start = i + 1
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(ticks):
            body.append(lines[i][len(indent) :] if lines[i].startswith(indent) else lines[i])
            i += 1
        i += 1
        if lang not in KNOWN:
            raise ValueError(
                f"{path}:{start}: a code block needs one of {KNOWN} as its language, not {lang!r}"
            )
        block = Block(
            page.path, start, lang, "\n".join(body) + "\n", pending.get("skip"), pending.get("file")
        )
        if "rtol" in pending:
            block.rtol = float(pending["rtol"])
        block.needs = pending.get("needs")
        pending = {}
        if lang == "text" and previous_runnable is not None and gap_only_blank:
            previous_runnable.output = block
        previous_runnable = block if lang in RUNNABLE else None
        gap_only_blank = True
        page.blocks.append(block)
    return page


# -- checking printed output -------------------------------------------------------------------------


def _numbers_match(want: str, got: str, rtol: float) -> bool:
    """Whether two numbers agree: within rtol, or within half a unit of want's last printed digit."""
    a, b = float(want.replace(",", "")), float(got.replace(",", ""))
    digits = want.split(".")[1] if "." in want else ""
    digits = re.split(r"[eE]", digits)[0]
    half_unit = 0.5 * 10.0 ** -len(digits)
    exponent = re.search(r"[eE]([-+]?\d+)", want)
    if exponent:
        half_unit *= 10.0 ** int(exponent.group(1))
    return math.isclose(a, b, rel_tol=rtol, abs_tol=half_unit)


def line_matches(want: str, got: str, rtol: float) -> bool:
    """Whether one printed line matches an expected one: same words, numbers within the tolerance."""
    parts = re.split(r"(\.\.\.)", want.strip())
    pattern = ""
    for part in parts:
        if part == "...":
            pattern += ".*?"
            continue
        pos = 0
        for m in NUMBER.finditer(part):
            pattern += re.escape(part[pos : m.start()]) + f"({NUMBER.pattern})"
            pos = m.end()
        pattern += re.escape(part[pos:])
    pattern = re.sub(r"(\\ )+", r"\\s+", pattern)
    match = re.fullmatch(pattern, got.strip())
    if not match:
        return False
    wanted = [m.group(0) for part in parts if part != "..." for m in NUMBER.finditer(part)]
    return all(_numbers_match(w, g, rtol) for w, g in zip(wanted, match.groups(), strict=True))


def check_output(block: Block, printed: str) -> None:
    """Every line of block.output appears, in order, in what the block printed."""
    assert block.output is not None
    got = [line for line in printed.splitlines() if line.strip()]
    at = 0
    for want in (line for line in block.output.code.splitlines() if line.strip() not in ("", "...")):
        while at < len(got) and not line_matches(want, got[at], block.output.rtol):
            at += 1
        if at == len(got):
            raise AssertionError(
                f"{block.where}: the output shown at {block.output.where} has {want.strip()!r}, "
                f"which the block did not print (rtol {block.output.rtol}); it printed:\n{printed}"
            )
        at += 1


# -- running a page ----------------------------------------------------------------------------------

DRIVER = r"""
import json, sys, traceback
names = {"__name__": "__main__"}
for message in sys.stdin:
    code = json.loads(message)
    try:
        exec(compile(code["source"], code["where"], "exec"), names)
        status = "ok"
    except BaseException:
        traceback.print_exc()
        status = "error"
    sys.stdout.flush(); sys.stderr.flush()
    print("\n@@docs-block-done@@ " + status, flush=True)
"""


def environment() -> dict[str, str]:
    """The blocks' environment: this checkout's package and `kr5sim` first, off-screen GL."""
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("MUJOCO_GL", "egl")
    env["PYTHONUNBUFFERED"] = "1"
    env["COLUMNS"] = "120"
    return env


def prepare_folder(folder: Path) -> None:
    """Links to the checkout's inputs, as a clone's root has them."""
    for name in ("examples", "models", "tests"):
        (folder / name).symlink_to(ROOT / name, target_is_directory=True)


def run_page(page: Page, folder: Path, timeout: float = 600.0) -> None:
    """Run a page's blocks in order in folder; raise AssertionError naming the first block that fails."""
    prepare_folder(folder)
    env = environment()
    python: subprocess.Popen[str] | None = None
    try:
        for block in page.blocks:
            if block.skip is not None or (block.needs and importlib.util.find_spec(block.needs) is None):
                continue
            if block.lang == "toml":
                _check_toml(block, folder)
            elif block.lang == "sh":
                _run_sh(block, folder, env, timeout)
            elif block.lang == "python" and block.file:
                _write_file(block, folder)
            elif block.lang == "python":
                if python is None:
                    python = subprocess.Popen(
                        [sys.executable, "-c", DRIVER],
                        cwd=folder,
                        env=env,
                        stdin=subprocess.PIPE,
                        stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT,
                        text=True,
                    )
                _run_python(block, python)
    finally:
        if python is not None:
            assert python.stdin is not None
            python.stdin.close()
            try:
                python.wait(timeout=30)
            except subprocess.TimeoutExpired:
                python.kill()
                python.wait()


def _check_toml(block: Block, folder: Path) -> None:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        tomllib.loads(block.code)
    except tomllib.TOMLDecodeError as exc:
        raise AssertionError(f"{block.where}: the TOML block does not parse: {exc}") from None
    if block.file:
        _write_file(block, folder)


def _write_file(block: Block, folder: Path) -> None:
    """Write a block to its `docs: file` name (a Python file must compile)."""
    assert block.file is not None
    if block.lang == "python":
        try:
            compile(block.code, block.where, "exec")
        except SyntaxError as exc:
            raise AssertionError(
                f"{block.where}: the Python file {block.file} does not compile: {exc}"
            ) from None
    target = folder / block.file
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(block.code, encoding="utf-8")


def _run_sh(block: Block, folder: Path, env: dict[str, str], timeout: float) -> None:
    done = subprocess.run(
        ["bash", "-c", "set -euo pipefail\n" + block.code],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    printed = done.stdout + done.stderr
    if done.returncode != 0:
        raise AssertionError(f"{block.where}: the shell block exited {done.returncode}:\n{printed}")
    if block.output is not None:
        check_output(block, printed)


def _run_python(block: Block, python: subprocess.Popen[str]) -> None:
    assert python.stdin is not None and python.stdout is not None
    python.stdin.write(json.dumps({"source": block.code, "where": block.where}) + "\n")
    python.stdin.flush()
    printed = []
    for line in python.stdout:
        if line.startswith("@@docs-block-done@@"):
            status = line.split()[1]
            break
        printed.append(line)
    else:
        raise AssertionError(f"{block.where}: the Python process ended:\n{''.join(printed)}")
    text = "".join(printed)
    if status != "ok":
        raise AssertionError(f"{block.where}: the Python block raised:\n{text}")
    if block.output is not None:
        check_output(block, text)
