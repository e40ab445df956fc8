"""Package-level contracts: the public API is what __all__ says, importing does nothing."""

from __future__ import annotations

import subprocess
import sys

import nnverify


def test_all_is_sorted_and_resolvable():
    assert list(nnverify.__all__) == sorted(nnverify.__all__)
    for name in nnverify.__all__:
        assert hasattr(nnverify, name), name


def test_public_names_are_in_all():
    public = {n for n in dir(nnverify) if not n.startswith("_")}
    modules = {n for n in public if type(getattr(nnverify, n)).__name__ == "module"}
    assert public - modules <= set(nnverify.__all__)


def test_import_is_light_and_silent():
    code = (
        "import sys, warnings\n"
        "warnings.simplefilter('error')\n"
        "import nnverify\n"
        "heavy = [m for m in ('cvxpy', 'matplotlib', 'scipy.spatial', 'sympy') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
    assert out.stderr == ""


def test_errors_have_builtin_mixins():
    assert issubclass(nnverify.InvalidInput, ValueError)
    assert issubclass(nnverify.SolverFailure, RuntimeError)
    assert issubclass(nnverify.NotCertified, RuntimeError)
    for cls in (nnverify.InvalidInput, nnverify.SolverFailure, nnverify.NotCertified):
        assert issubclass(cls, nnverify.NNVerifyError)


def test_old_module_paths_warn_and_alias_the_new_modules():
    import importlib
    import sys
    import warnings

    import nnverify.geometry.voronoi as new

    sys.modules.pop("nnverify.voronoi", None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = importlib.import_module("nnverify.voronoi")
    assert old is new
    assert old.__spec__.name == "nnverify.geometry.voronoi"
    assert any(issubclass(w.category, DeprecationWarning) and "nnverify.geometry.voronoi" in str(w.message)
               for w in caught)
