"""The layout keeps its promises: imports run one way, modules stay small, no machine paths.

The rooms and what each may import (besides itself) are declared once, in :data:`ALLOWED`;
``README.md`` ("Architecture") draws the same graph. Every project module is parsed (never
imported) and each ``import`` / ``from ... import`` of a project module is checked:

- against :data:`ALLOWED` (an arrow the wrong way is reported with file and line);
- function-local imports of project modules are forbidden everywhere: a deferred import that
  dodges a cycle is a module in the wrong room (``STYLE.md``);
- ``importlib.import_module`` / ``__import__`` only in the CLI (its command table);
- module-level imports form no cycle, within a room or across rooms;
- the symbol level imports only the standard library, numpy and scipy from outside.

``test_checker_sees_a_wrong_arrow`` runs the checker on a copy of a real module with one
wrong import added, so the checker itself is shown to fail when it should.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: import package -> folder
PACKAGES = {
    "mimetic": "mimetic",
    "mimetic_robot": "robot",
    "mimetic_control": "control",
    "mimetic_scenarios": "scenarios",
    "mimetic_benchmarks": "benchmarks",
}

#: module prefix -> room (longest prefix wins)
ROOMS = {
    "mimetic": "base",
    "mimetic.errors": "base",
    "mimetic.paths": "base",
    "mimetic.config": "base",
    "mimetic.symbols": "symbols",
    "mimetic.interaction": "interaction",
    "mimetic.mocap": "mocap",
    "mimetic.stream": "stream",
    "mimetic.datasets": "datasets",
    "mimetic.evaluation": "evaluation",
    "mimetic.plotting": "plotting",
    "mimetic.cli": "cli",
    "mimetic_robot": "robot",
    "mimetic_control": "control",
    "mimetic_scenarios": "scenarios",
    "mimetic_benchmarks": "benchmarks",
}

_LIBRARY = {"base", "symbols", "interaction", "mocap", "stream", "datasets"}
#: room -> rooms it may import (besides itself)
ALLOWED: dict[str, set[str]] = {
    "base": set(),
    "symbols": {"base"},
    "interaction": {"base", "symbols"},
    "mocap": {"base"},
    "stream": {"base", "mocap"},
    "datasets": {"base"},
    "evaluation": {"base", "symbols", "datasets", "interaction"},
    "plotting": {"base", "symbols"},
    "robot": _LIBRARY,
    "control": _LIBRARY | {"robot"},
    "scenarios": _LIBRARY | {"evaluation", "plotting", "robot", "control"},
    "benchmarks": _LIBRARY | {"evaluation", "plotting", "robot", "control", "scenarios"},
    "cli": set(ROOMS.values()) - {"cli"},
}

#: third-party packages the symbol level may use (plus the standard library)
SYMBOLS_THIRD_PARTY = {"numpy", "scipy"}
#: longest production module [lines] ("about 400", issue 10)
MAX_LINES = 420


@dataclass(frozen=True)
class Violation:
    path: str
    line: int
    what: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.what}"


def room_of(module: str) -> str | None:
    """Room of a dotted module name, or None for modules outside the project."""
    best = None
    for prefix in ROOMS:
        if (module == prefix or module.startswith(prefix + ".")) and (
            best is None or len(prefix) > len(best)
        ):
            best = prefix
    return None if best is None else ROOMS[best]


def project_modules() -> Iterator[tuple[str, Path]]:
    """Every project module as (dotted name, file)."""
    for pkg, folder in PACKAGES.items():
        for f in sorted((ROOT / folder).rglob("*.py")):
            parts = f.relative_to(ROOT / folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join((pkg, *parts)), f


def _resolve(module: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    base = base if is_pkg else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: str, path: Path, source: str | None = None
               ) -> list[tuple[str, int, bool, bool]]:
    """(imported module, line, function-local?, only under TYPE_CHECKING?) for one file."""
    tree = ast.parse(source if source is not None else path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    out: list[tuple[str, int, bool, bool]] = []

    def visit(node: ast.AST, in_func: bool, type_only: bool) -> None:
        for child in ast.iter_child_nodes(node):
            f = in_func or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            t = type_only or (
                isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test)
            )
            if isinstance(child, ast.Import):
                out.extend((a.name, child.lineno, in_func, type_only) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                target = _resolve(module, is_pkg, child)
                out.append((target, child.lineno, in_func, type_only))
                for a in child.names:  # ``from mimetic import config`` imports a module
                    sub = f"{target}.{a.name}"
                    if room_of(sub) is not None and (ROOT / _file_of(sub)).exists():
                        out.append((sub, child.lineno, in_func, type_only))
            visit(child, f, t)

    visit(tree, False, False)
    return out


def _file_of(module: str) -> str:
    pkg, *rest = module.split(".")
    folder = PACKAGES.get(pkg, pkg)
    return str(Path(folder, *rest)) + ".py"


def check_module(module: str, path: Path, source: str | None = None) -> list[Violation]:
    """Every layout rule broken by one module."""
    here = room_of(module)
    assert here is not None, module
    rel = str(path.relative_to(ROOT))
    text = source if source is not None else path.read_text()
    bad: list[Violation] = []
    for target, line, local, _type_only in imports_of(module, path, text):
        there = room_of(target)
        top = target.split(".")[0]
        if there is None:
            if here == "symbols" and top not in SYMBOLS_THIRD_PARTY and (
                top not in sys.stdlib_module_names
            ):
                bad.append(Violation(rel, line, f"the symbol level imports {target!r} "
                                                "(only the standard library, numpy, scipy)"))
            continue
        if local:
            bad.append(Violation(rel, line, f"function-local import of {target!r}: move it to "
                                            "the top, or the code to the right room"))
        if there != here and there not in ALLOWED[here]:
            bad.append(Violation(rel, line, f"room {here!r} imports {target!r} (room "
                                            f"{there!r}); allowed: {sorted(ALLOWED[here])}"))
    if here != "cli":
        tree = ast.parse(text)
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                name = ast.unparse(node.func)
                if name in ("importlib.import_module", "import_module", "__import__"):
                    bad.append(Violation(rel, node.lineno, f"dynamic import {name}() outside "
                                                           "the CLI"))
    return bad


def module_graph() -> dict[str, set[str]]:
    """Module-level imports between project modules (TYPE_CHECKING blocks excluded)."""
    mods = dict(project_modules())
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        for target, _line, local, type_only in imports_of(m, p):
            if local or type_only:
                continue
            while target and target not in mods:
                target = target.rpartition(".")[0]
            if target and target != m and not m.startswith(target + "."):
                graph[m].add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(u: str) -> list[str] | None:
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if v not in state and (c := dfs(v)):
                return c
        stack.pop()
        state[u] = 2
        return None

    for u in sorted(graph):
        if u not in state and (c := dfs(u)):
            return c
    return None


# -- tests --------------------------------------------------------------------------------------

def test_every_module_has_a_room() -> None:
    missing = [m for m, _ in project_modules() if room_of(m) is None]
    assert not missing


def test_imports_run_one_way() -> None:
    bad = [v for m, p in project_modules() for v in check_module(m, p)]
    assert not bad, "layout broken:\n" + "\n".join(map(str, bad))


def test_no_import_cycle() -> None:
    cycle = find_cycle(module_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_checker_sees_a_wrong_arrow() -> None:
    path = ROOT / "mimetic" / "symbols" / "space.py"
    src = path.read_text()
    assert not check_module("mimetic.symbols.space", path, src)
    broken = src + "\nimport mimetic_robot.model\n"
    found = check_module("mimetic.symbols.space", path, broken)
    assert any("mimetic_robot.model" in v.what for v in found)
    local = src + "\n\ndef f():\n    from mimetic.symbols import mds\n    return mds\n"
    assert any("function-local" in v.what for v in check_module("mimetic.symbols.space",
                                                                  path, local))
    assert any("symbol level imports 'yaml'" in v.what
               for v in check_module("mimetic.symbols.space", path, src + "\nimport yaml\n"))
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_modules_stay_small() -> None:
    long = {str(p.relative_to(ROOT)): n for _, p in project_modules()
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def _tracked_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / line for line in out.splitlines() if line]


#: absolute paths of a machine (work, home, temporary folders)
_MACHINE_PATHS = ("/work/", "/home/", "/root/", "/tmp/", "/Users/", "C:\\Users")


def test_no_machine_paths_in_tracked_files() -> None:
    hits = []
    for f in _tracked_files():
        if f.suffix in (".png", ".mp4", ".npz") or not f.is_file():
            continue
        try:
            text = f.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for i, line in enumerate(text.splitlines(), 1):
            if any(m in line for m in _MACHINE_PATHS) and f.name != "test_layout.py":
                hits.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()[:90]}")
    assert not hits, "machine paths in tracked files:\n" + "\n".join(hits)
