"""Old module paths of the flat layout, kept importable with a DeprecationWarning.

Until 0.2 the package was flat (``nnverify.voronoi``, ``nnverify.system``, ...). The modules now
live in one sub-package per object of the paper; a user's ``import nnverify.voronoi`` gets the
new module object (the same one, so ``isinstance`` and monkeypatching keep working) and a
DeprecationWarning naming the new path.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings

# old public module -> new module
MOVED = {
    "nnverify.exact": "nnverify.numbers.exact",
    "nnverify.actionset": "nnverify.geometry.actionset",
    "nnverify.nearest": "nnverify.geometry.nearest",
    "nnverify.assumption": "nnverify.geometry.assumption",
    "nnverify.polar": "nnverify.geometry.polar",
    "nnverify.voronoi": "nnverify.geometry.voronoi",
    "nnverify.certificates": "nnverify.certify.delta",
    "nnverify.graphs": "nnverify.loop.graphs",
    "nnverify.system": "nnverify.loop.system",
    "nnverify.simulation": "nnverify.loop.simulation",
    "nnverify.bounds_consensus": "nnverify.bounds.consensus",
    "nnverify.bounds_formation": "nnverify.bounds.formation",
    "nnverify.worst_case": "nnverify.bounds.worst_case",
    "nnverify.montecarlo": "nnverify.study.montecarlo",
    "nnverify.figures": "nnverify.study.figures",
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, new_name: str) -> None:
        self.new_name = new_name

    def create_module(self, spec):  # noqa: D102 - importlib protocol
        module = importlib.import_module(self.new_name)
        self._real = (module.__spec__, module.__loader__)
        return module

    def exec_module(self, module) -> None:  # noqa: D102 - the new module is already executed
        # importlib stamped the alias spec on the shared module object; give it its own back
        module.__spec__, module.__loader__ = self._real


class _MovedFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):  # noqa: D102 - importlib protocol
        new_name = MOVED.get(fullname)
        if new_name is None:
            return None
        warnings.warn(
            f"{fullname} moved to {new_name}; import it from there (or use the names exported by "
            "nnverify itself). The old path will be removed in a later release.",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new_name))


def install() -> None:
    """Put the finder for the old paths on ``sys.meta_path`` (idempotent)."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedFinder())
