"""The layout of the package (docs/ARCHITECTURE.md): module-level imports only, no circles, floors.

The floors themselves are import-linter contracts in pyproject.toml (``lint-imports``); these
tests keep the two rules import-linter does not see: an nnverify import hidden inside a function
(which is how an import circle hides), and a circle between modules of one sub-package.
"""

from __future__ import annotations

import ast
import importlib.util
import os
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "nnverify"


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PACKAGE.rglob("*.py")):
        parts = list(f.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def _imported(node: ast.AST, module: str, is_package: bool) -> list[str]:
    """Absolute names an import statement brings in (relative imports resolved)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = module.split(".")
            base = base[: len(base) - node.level + (1 if is_package else 0)]
            name = ".".join(base + ([node.module] if node.module else []))
        else:
            name = node.module or ""
        return [name] + [f"{name}.{a.name}" for a in node.names]
    return []


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def function_level_imports(tree: ast.AST, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, statement) of every nnverify import inside a function body."""
    found = []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for sub in ast.walk(fn):
                names = _imported(sub, module, is_package)
                if any(n == "nnverify" or n.startswith("nnverify.") for n in names):
                    found.append((sub.lineno, ast.unparse(sub)))
    return sorted(set(found))


def module_level_edges(modules: dict[str, Path]) -> dict[str, set[str]]:
    """module -> nnverify modules it imports when it is executed (TYPE_CHECKING blocks skipped)."""
    edges: dict[str, set[str]] = {}
    for mod, f in modules.items():
        tree = ast.parse(f.read_text(encoding="utf-8"))
        targets: set[str] = set()
        stack = list(tree.body)
        while stack:
            node = stack.pop()
            if isinstance(node, ast.If) and _is_type_checking(node):
                stack.extend(node.orelse)
                continue
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                continue  # class bodies hold no imports here; functions are checked separately
            if isinstance(node, (ast.If, ast.Try, ast.With)):
                for field in ("body", "orelse", "finalbody", "handlers"):
                    for child in getattr(node, field, []):
                        stack.extend(child.body if isinstance(child, ast.ExceptHandler) else [child])
                continue
            for name in _imported(node, mod, f.name == "__init__.py"):
                if name in modules and name != mod:
                    targets.add(name)
        edges[mod] = targets
    return edges


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One import circle as a list of modules, or None (iterative depth-first search)."""
    state: dict[str, int] = {}
    for root in sorted(edges):
        if state.get(root):
            continue
        path, iters = [root], [iter(sorted(edges[root]))]
        state[root] = 1
        while path:
            nxt = next(iters[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                iters.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                iters.append(iter(sorted(edges.get(nxt, ()))))
    return None


def test_no_function_level_imports_of_nnverify_modules():
    offenders = []
    for mod, f in _modules().items():
        tree = ast.parse(f.read_text(encoding="utf-8"))
        for line, stmt in function_level_imports(tree, mod, f.name == "__init__.py"):
            offenders.append(f"{f.relative_to(PACKAGE.parent)}:{line}: {stmt}")
    assert not offenders, "nnverify imports inside functions (hoist them; a circle means code must move down):\n" + \
        "\n".join(offenders)


def test_no_import_circles_between_modules():
    edges = module_level_edges(_modules())
    # the package's own __init__ re-exports lazily and the old-path aliases import at run time only
    edges = {m: {t for t in ts if t != "nnverify"} for m, ts in edges.items()}
    cycle = find_cycle(edges)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_the_checks_can_fail():
    src = "def f():\n    from nnverify.loop import system\n    import numpy\n"
    assert function_level_imports(ast.parse(src), "nnverify.x", False) == [
        (2, "from nnverify.loop import system")]
    rel = "def f():\n    from .system import x\n"
    assert function_level_imports(ast.parse(rel), "nnverify.loop.y", False) == [(2, "from .system import x")]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


@pytest.mark.skipif(importlib.util.find_spec("importlinter") is None, reason="import-linter not installed")
def test_import_linter_contracts_are_kept():
    from importlinter.cli import lint_imports

    root = PACKAGE.parent
    cwd = os.getcwd()
    os.chdir(root)
    try:
        code = lint_imports(config_filename=str(root / "pyproject.toml"), no_cache=True)
    finally:
        os.chdir(cwd)
    assert code == 0, "lint-imports reports a broken contract (run `lint-imports` for details)"


def long_functions(tree: ast.AST, limit: int) -> list[tuple[str, int]]:
    """(name, lines) of the functions longer than ``limit`` lines (docstring included)."""
    return [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > limit]


def test_sizes_modules_at_most_600_lines_and_few_long_functions():
    big_modules, long = [], []
    for mod, f in _modules().items():
        text = f.read_text(encoding="utf-8")
        if text.count("\n") > 600:
            big_modules.append(mod)
        long += [f"{mod}.{name} ({n} lines)" for name, n in long_functions(ast.parse(text), 100)]
    assert not big_modules, f"modules over 600 lines (split them): {big_modules}"
    assert len(long) <= 5, f"more than 5 functions over 100 lines: {long}"
    assert long_functions(ast.parse("def f():\n" + "    x = 1\n" * 120), 100) == [("f", 121)]
