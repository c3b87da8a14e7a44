"""The code's shape holds: the docs' layout page lists every module,
only the rendering layer touches OpenGL, only the app prints, and the repository stands alone."""

from __future__ import annotations

import ast
import re
import subprocess
from pathlib import Path

import pytest

import kr5sim

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "kr5sim"
MODULES = sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _rel(path: Path) -> str:
    return path.relative_to(PACKAGE).as_posix()


def _layout_tree() -> set[str]:
    """The modules the layout page's tree (docs/layout.md) names, as paths inside src/kr5sim/."""
    readme = (ROOT / "docs" / "layout.md").read_text(encoding="utf-8")
    start = readme.index("\nsrc/kr5sim/\n")
    listed, stack = set(), []  # stack: (indent, folder) of the folders above the current line
    for line in readme[start + 1 :].splitlines()[1:]:
        if not line.startswith("  "):
            break  # the end of the src/kr5sim/ tree
        indent = len(line) - len(line.lstrip())
        names = line.strip().split("  ")[0]  # the first column: names; the rest is the description
        stack = [(i, f) for i, f in stack if i < indent]
        prefix = "".join(f for _, f in stack)
        if names.endswith("/"):
            stack.append((indent, names))
        for name in (n.strip() for n in names.split(",")):
            if name.endswith(".py"):
                listed.add(prefix + name)
    return listed


def test_the_layout_page_lists_every_module_and_nothing_else() -> None:
    """Every module of the package is named in docs/layout.md's tree (a subpackage's __init__ by
    its folder), and every module named there exists."""
    listed = _layout_tree()
    modules = {_rel(p) for p in MODULES}
    expected = {m for m in modules if not (m.endswith("/__init__.py") and m.count("/") == 1)}
    assert expected - listed == set(), "modules missing from docs/layout.md"
    assert listed - modules == set(), "docs/layout.md names modules that do not exist"


def _calls(module: Path) -> list[str]:
    """Dotted names of everything called in a module (`mujoco.Renderer`, `print`, ...)."""
    out = []
    for node in ast.walk(ast.parse(module.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call):
            out.append(ast.unparse(node.func))
    return out


@pytest.mark.parametrize("module", MODULES, ids=_rel)
def test_only_viz_touches_opengl_and_only_app_prints(module: Path) -> None:
    """OpenGL (MuJoCo's Renderer, the MUJOCO_GL choice) lives in viz/; print only in app/."""
    rel = _rel(module)
    calls = _calls(module)
    text = module.read_text(encoding="utf-8")
    if not rel.startswith("viz/"):
        assert not any(c.endswith("Renderer") for c in calls)
        assert 'environ["MUJOCO_GL"]' not in text and "find_library" not in text
    if not rel.startswith("app/"):
        assert "print" not in calls and "sys.stderr" not in text


def test_repository_stands_alone() -> None:
    """No tracked file points outside the repository or at the issue tracker."""
    outside = re.compile(r"\.\./" + "shared|" + r"\bissue" + r"s? #?\d+", re.IGNORECASE)
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True)
    hits = []
    for name in files.stdout.split():
        path = ROOT / name
        if path.suffix in {".png", ".mp4", ".npz"} or not path.is_file():
            continue
        for k, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if outside.search(line):
                hits.append(f"{name}:{k}: {line.strip()}")
    assert hits == []


def test_license_and_model_readme() -> None:
    """The MIT licence pyproject declares is there; the model README starts by naming the MuJoCo it needs."""
    assert "MIT License" in (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert 'license = "MIT"' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    model_readme = (ROOT / "models" / "README.md").read_text(encoding="utf-8")
    assert re.search(r"^Requires MuJoCo \d+\.\d+(\.\d+)? or later", model_readme, re.MULTILINE)


def test_public_names_resolve() -> None:
    """Every name in kr5sim.__all__ exists, and the errors share one base."""
    for name in kr5sim.__all__:
        assert hasattr(kr5sim, name), name
    for name in ("Kr5simError", "InputError", "ModelError", "UnreachableError", "PlanningError"):
        assert issubclass(getattr(kr5sim, name), kr5sim.Kr5simError)
    assert issubclass(kr5sim.SimulationError, kr5sim.Kr5simError)
    assert issubclass(kr5sim.RenderError, kr5sim.Kr5simError)
    assert issubclass(kr5sim.Kr5simWarning, UserWarning)
