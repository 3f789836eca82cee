"""The packages form layers: no import cycle between packages, none between modules.

An AST walk over ``hgdl/`` (every import, including those deferred into functions: a deferred
import is still a dependency; only imports under ``if TYPE_CHECKING:``, which never run and
serve annotations alone, are left out).  The package of a module is its
first component below ``hgdl`` (``hgdl.runtime.hlsa`` -> ``runtime``); the modules directly in
``hgdl/`` (errors, files, protocol, testing, machine) are units of their own, and the package
root ``hgdl/__init__.py`` (the public surface) may import anything and only the CLI, the top
layer, imports it (for the version).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "hgdl"


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(path: Path, name: str) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):  # annotation-only imports out first (ast.walk queues children)
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                child.body = [ast.Pass()]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            subs = {f"{base}.{a.name}" for a in node.names} & MODULES.keys()
            found.update(subs)  # `from pkg import module` depends on the module ...
            if len(subs) < len(node.names):  # ... and on pkg only for names defined there
                found.add(base)
    ancestors = {".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 1)}
    return {m for m in found if m in MODULES and m != name and m not in ancestors}


GRAPH = {name: _imports(path, name) for name, path in MODULES.items()}


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "hgdl"


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (as a path that ends where it starts), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_walk_sees_the_package() -> None:
    assert "hgdl.runtime.hlsa" in MODULES and "hgdl.schemes.base" in GRAPH["hgdl.runtime.hlsa"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_only_the_cli_imports_the_package_root() -> None:
    offenders = sorted(
        m for m, deps in GRAPH.items() if _unit(m) not in ("hgdl", "cli") and "hgdl" in deps
    )
    assert offenders == []


def test_no_cycle_between_modules() -> None:
    assert _cycle(GRAPH) is None


def test_no_cycle_between_packages() -> None:
    units: dict[str, set[str]] = {}
    for module, deps in GRAPH.items():
        if module == "hgdl":
            continue
        units.setdefault(_unit(module), set()).update(
            _unit(d) for d in deps if _unit(d) != _unit(module)
        )
    assert _cycle(units) is None, units


@pytest.mark.parametrize("low", ["errors", "files", "protocol", "native", "theory", "schemes"])
def test_the_bottom_layers_import_no_runtime_analysis_or_cli(low: str) -> None:
    for module, deps in GRAPH.items():
        if _unit(module) == low:
            assert not {_unit(d) for d in deps} & {"runtime", "analysis", "cli", "machine"}, module
