"""The proof obligations (proofs/) use only the public API of nnverify.

Allowed: ``from nnverify import NAME`` and ``from nnverify.<subpkg> import NAME`` where subpkg is a
sub-package (its ``__init__.py`` is the public face) and NAME is public (no leading underscore)
and listed in that face's ``__all__``. Forbidden: ``nnverify.<subpkg>.<module>`` paths, private
names, ``import nnverify.x`` forms that reach into modules, and imports of nnverify inside
functions.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROOF_FILES = sorted((ROOT / "proofs").glob("*.py"))


def _violations(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    top = set(map(id, tree.body))
    out = []
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "nnverify" or a.name.startswith("nnverify."):
                    out.append(f"{where}: 'import {a.name}' (use 'from nnverify[.<subpkg>] import NAME')")
        elif isinstance(node, ast.ImportFrom) and node.module and (
                node.module == "nnverify" or node.module.startswith("nnverify.")):
            parts = node.module.split(".")
            if len(parts) > 2:
                out.append(f"{where}: imports from the module {node.module} (not a public face)")
                continue
            if id(node) not in top:
                out.append(f"{where}: function-level import of {node.module}")
            face = importlib.import_module(node.module)
            if len(parts) == 2 and not hasattr(face, "__path__"):
                out.append(f"{where}: {node.module} is a module, not a sub-package face")
            public = set(getattr(face, "__all__", ()))
            for a in node.names:
                if a.name.startswith("_"):
                    out.append(f"{where}: private name {a.name} of {node.module}")
                elif a.name not in public:
                    out.append(f"{where}: {a.name} is not in {node.module}.__all__")
    return out


@pytest.mark.parametrize("path", PROOF_FILES, ids=lambda p: p.name)
def test_proofs_use_only_the_public_api(path):
    assert _violations(path) == []


def test_checker_catches_module_paths_and_private_names(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from nnverify.loop.graphs import laplacian\nfrom nnverify.loop import _types\n"
                   "import nnverify.bounds\n\ndef f():\n    from nnverify.loop import lambda2\n")
    got = _violations(bad)
    assert len(got) == 4, got


def test_audit_imports_proofs_normally():
    src = (ROOT / "nnverify" / "audit" / "run.py").read_text(encoding="utf-8")
    assert "spec_from_file_location" not in src and "sys.modules" not in src
    import proofs

    assert Path(proofs.__file__).resolve().parent == ROOT / "proofs"
