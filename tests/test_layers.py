"""The layer rules of eomopt's package docstring hold: imports point down, no cycles (ast, no import)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "eomopt"

#: The layers, bottom up, as the package docstring declares them: each part of the package
#: (a top-level module or a sub-package) may import only from its own layer or from below.
LAYERS = (
    ("eomopt", "errors", "names", "arrays", "checks", "tables", "files", "progress"),
    ("exact",),
    ("model",),
    ("mechanics",),
    ("formulations",),
    ("solvers",),
    ("analysis",),
    ("report",),
    ("paper",),
    ("tools", "api"),
    ("cli",),
)
RANK = {part: i for i, layer in enumerate(LAYERS) for part in layer}
#: Modules checked against another layer than their package's: none (eomopt.tools.reproduce, the
#: orchestrator of sweeps, figures and the OpenSim comparison, left the paper package for tools).
KNOWN_EXCEPTIONS: dict[str, str] = {}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _exports() -> dict[str, str]:
    """eomopt._EXPORTS (public name → defining module), read from the source."""
    tree = ast.parse((ROOT / "__init__.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(getattr(t, "id", "") == "_EXPORTS" for t in targets):
                return ast.literal_eval(node.value)
    raise AssertionError("eomopt/__init__.py defines no _EXPORTS")


def _resolve(name: str) -> str:
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


def _imports(module: str, path: Path) -> set[str]:
    """Every eomopt module ``module`` imports, at module level and inside functions.

    ``from eomopt import X`` counts as an import of the module that defines X (through
    ``eomopt._EXPORTS``); ``__version__`` is the root package's own.
    """
    exports = _exports()
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(_resolve(a.name) for a in node.names if a.name.split(".")[0] == "eomopt")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "eomopt":
                continue
            for alias in node.names:
                if source == "eomopt" and alias.name in exports:
                    found.add(_resolve(exports[alias.name]))
                else:
                    full = f"{source}.{alias.name}"
                    found.add(full if full in MODULES else _resolve(source))
    found.discard(module)
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def part_of(module: str) -> str:
    """The part of the package a module belongs to: ``eomopt.solvers.engine`` → ``solvers``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "eomopt"


def layer_of(module: str) -> int:
    return RANK[KNOWN_EXCEPTIONS.get(module, part_of(module))]


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of a directed graph, or None (depth-first search)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_every_part_of_the_package_has_a_layer():
    """Each top-level module and sub-package of eomopt is declared in LAYERS."""
    assert {part_of(m) for m in MODULES} <= set(RANK), sorted({part_of(m) for m in MODULES} - set(RANK))


def test_imports_point_down_the_layers():
    """Every import (module level and function level) goes to the same layer or one below."""
    up = sorted(f"{m} -> {t}" for m, targets in GRAPH.items() for t in targets if layer_of(t) > layer_of(m))
    assert not up, "imports that point up the layers:\n" + "\n".join(up)


def test_the_exact_kernel_imports_only_the_bottom_layer():
    """eomopt.exact imports nothing of eomopt above errors, arrays and checks (and the root's __version__)."""
    allowed = {"eomopt", "eomopt.errors", "eomopt.arrays", "eomopt.checks"}
    bad = sorted(f"{m} -> {t}" for m, targets in GRAPH.items() if part_of(m) == "exact"
                 for t in targets if part_of(t) != "exact" and t not in allowed)
    assert not bad, bad


def test_the_bottom_layer_imports_only_itself():
    """errors, names, arrays, checks, tables, files and progress import nothing above them (tables: no model)."""
    bad = sorted(f"{m} -> {t}" for m, targets in GRAPH.items() if layer_of(m) == 0
                 for t in targets if layer_of(t) != 0)
    assert not bad, bad


def test_no_cycle_between_parts_of_the_package():
    """The graph of the package's parts (sub-packages, top-level modules) has no cycle."""
    graph = defaultdict(set)
    for m, targets in GRAPH.items():
        for t in targets:
            if part_of(t) != part_of(m):
                graph[part_of(m)].add(part_of(t))
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_no_cycle_between_modules():
    """No module imports, directly or through others, a module that imports it (function level included).

    A package's ``__init__`` re-exporting its modules is not an edge of a cycle here: importing
    a submodule runs its package's ``__init__`` first, but the module does not depend on it.
    """
    graph = {m: {t for t in targets if not m.startswith(t + ".")} for m, targets in GRAPH.items()}
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


@pytest.mark.parametrize("module, expected", [("eomopt.solvers.engine", "solvers"), ("eomopt.checks", "checks"),
                                              ("eomopt", "eomopt")])
def test_part_of_names_the_part(module, expected):
    """part_of maps a module to its top-level part."""
    assert part_of(module) == expected


def test_cycle_finds_a_cycle_and_none_in_a_chain():
    """The cycle search reports a -> b -> a and nothing for a -> b -> c."""
    assert _cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}}) is None
