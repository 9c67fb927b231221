"""The layout's rules, checked on the source: who may import whom, and one error root.

Between the four packages: ``fmu_src`` (the generic runtime and packager) imports none of the
others; ``plant`` imports neither ``controller`` nor ``cosim``; ``controller`` does not import
``cosim``.  Inside ``cosim`` the subpackages form layers, each importing only those before it:
``errors``, ``registry``, ``results``, ``master``, ``experiments``, ``studies``, ``commands``
(and the ``examples`` on top).  Every import counts, also those inside functions.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("fmu_src", "plant", "controller", "cosim")
#: package -> the other packages it must never import
FORBIDDEN = {
    "fmu_src": {"plant", "controller", "cosim"},
    "plant": {"controller", "cosim"},
    "controller": {"cosim"},
    "cosim": set(),
}
COSIM_LAYERS = ("errors", "registry", "results", "master", "experiments", "studies", "commands", "examples")


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """``(line, dotted module)`` of every absolute import in the file, at any depth."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
            # "from cosim import registry" imports the submodule cosim.registry
            out += [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
    return out


def sources(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", PACKAGES)
def test_import_direction_between_packages(package):
    bad = [f"{p.relative_to(ROOT)}:{line}: imports {mod}"
           for p in sources(package) for line, mod in imported_modules(p)
           if mod.split(".")[0] in FORBIDDEN[package]]
    assert not bad, "\n".join(bad)


def test_cosim_subpackages_are_layers():
    rank = {name: i for i, name in enumerate(COSIM_LAYERS)}
    bad = []
    for p in sources("cosim"):
        parts = p.relative_to(ROOT / "cosim").parts
        if len(parts) == 1 and parts[0] == "__init__.py":
            continue  # the package's lazy public API may name any layer
        layer = parts[0].removesuffix(".py")
        assert layer in rank, f"cosim/{parts[0]} is in no layer of {COSIM_LAYERS}: add it to the rule"
        for line, mod in imported_modules(p):
            bits = mod.split(".")
            if bits[0] == "cosim" and len(bits) > 1 and bits[1] in rank and rank[bits[1]] > rank[layer]:
                bad.append(f"{p.relative_to(ROOT)}:{line}: layer {layer!r} imports the later layer {mod}")
    assert not bad, "\n".join(bad)


def test_the_rule_would_catch_a_violation(tmp_path):
    """The checker itself: an import inside a function body is seen."""
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from cosim.registry import MODELS\n    import plant.arm\n")
    assert [m for _, m in imported_modules(f)] == ["cosim.registry", "cosim.registry.MODELS", "plant.arm"]


def _error_classes():
    """Every exception class defined in any module of the four packages (warnings aside)."""
    for package in PACKAGES:
        for info in pkgutil.walk_packages([str(ROOT / package)], prefix=f"{package}."):
            module = importlib.import_module(info.name)
            for _, obj in inspect.getmembers(module, inspect.isclass):
                if (issubclass(obj, BaseException) and not issubclass(obj, Warning)
                        and obj.__module__ == module.__name__):
                    yield obj


def test_every_error_has_the_project_root():
    from fmu_src.errors import ArnnCosimError

    classes = list(_error_classes())
    assert len(classes) >= 15
    orphans = [c.__qualname__ for c in classes if not issubclass(c, ArnnCosimError)]
    assert not orphans, f"errors outside the ArnnCosimError hierarchy: {orphans}"


def test_one_parameter_error():
    import controller.errors
    import cosim.errors
    import fmu_src.errors
    import plant.errors

    assert plant.errors.ParameterError is controller.errors.ParameterError is cosim.errors.ParameterError \
        is fmu_src.errors.ParameterError


def test_one_parameter_definition_type_and_one_range_check():
    """Plant data and controller gains are declared with the same type, checked by the same range
    (a Real's :class:`Range`, a Boolean's or Enumeration's :class:`Choice`)."""
    from controller.parameters import TABLES
    from fmu_src.parameters import ParameterDef
    from fmu_src.ranges import Choice, Range
    from plant.arm import PARAMETER_KINDS

    defs = [*PARAMETER_KINDS, *(d for table in TABLES.values() for d in table)]
    assert all(type(d) is ParameterDef for d in defs)
    assert all(type(d.range) in (Range, Choice) for d in defs)
    assert any(type(d.range) is Choice for d in defs)  # the servo switches are Booleans
    kinds = {d.name: d for d in PARAMETER_KINDS}
    assert kinds["payload"].variability == "tunable" and kinds["m"].variability == "fixed"


# -- the public API: one level per package, visible to dir() and to editors, all documented --

API_PACKAGES = ("cosim", "plant", "controller", "fmu_src")
#: Packages whose names come lazily: editors see them through an ``if TYPE_CHECKING:`` block.
LAZY_PACKAGES = ("cosim", "plant", "controller")


@pytest.mark.parametrize("package", API_PACKAGES)
def test_every_public_name_imports_and_dir_lists_it(package):
    module = importlib.import_module(package)
    assert module.__all__ and len(set(module.__all__)) == len(module.__all__)
    if package in LAZY_PACKAGES:
        missing = [n for n in module.__all__ if n not in dir(module)]
        assert not missing, f"dir({package}) lacks {missing}"
    for name in module.__all__:
        assert getattr(module, name) is not None, name
        namespace: dict = {}
        exec(f"from {package} import {name}", namespace)  # noqa: S102 - the import statement itself
        assert namespace[name] is getattr(module, name)


def _names_editors_see(path: Path) -> set[str]:
    """Names an ``__init__.py`` binds at import time or imports under ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in tree.body:
        body = node.body if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING" else [node]
        for stmt in body:
            if isinstance(stmt, (ast.Import, ast.ImportFrom)):
                names |= {(a.asname or a.name).split(".")[0] for a in stmt.names}
            elif isinstance(stmt, (ast.FunctionDef, ast.ClassDef)):
                names.add(stmt.name)
            elif isinstance(stmt, ast.Assign):
                names |= {t.id for t in stmt.targets if isinstance(t, ast.Name)}
    return names


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_editors_see_every_public_name(package):
    module = importlib.import_module(package)
    unseen = set(module.__all__) - _names_editors_see(ROOT / package / "__init__.py")
    assert not unseen, f"{package}/__init__.py: add {sorted(unseen)} to its 'if TYPE_CHECKING:' imports"


@pytest.mark.parametrize("package", API_PACKAGES)
def test_the_api_reference_has_one_page_per_package_with_every_public_name(package):
    """docs/api/<package>.rst lists exactly the package's public names, each by the path of the
    module that defines it, which holds the very object the package gives."""
    page = ROOT / "docs" / "api" / f"{package}.rst"
    text = page.read_text()
    entries = [line.strip().lstrip("~") for line in text.split(".. autosummary::", 1)[1].splitlines()
               if line.strip() and not line.strip().startswith(":")]
    module = importlib.import_module(package)
    assert sorted(e.rsplit(".", 1)[-1] for e in entries) == sorted(module.__all__), page
    for entry in entries:
        path, name = entry.rsplit(".", 1)
        try:
            obj = getattr(importlib.import_module(path), name)
        except ModuleNotFoundError:
            obj = importlib.import_module(entry)
        assert obj is getattr(module, name), f"{page}: {entry} is not {package}.{name}"


def test_importing_the_packages_imports_nothing_heavy():
    """``import cosim`` (every ``arnn-cosim`` command) and ``import controller`` load no numerical
    library: their names are imported on first use."""
    import subprocess
    import sys

    code = ("import sys, cosim, controller; heavy = ('numpy', 'fmpy', 'casadi', 'matplotlib', 'scipy', 'sympy'); "
            "print(sorted({m.split('.')[0] for m in sys.modules} & set(heavy)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
