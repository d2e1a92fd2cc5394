"""The package contracts of docs/ARCHITECTURE.md, checked on the source itself.

- ``taichi_dem`` and ``mechanism`` never import each other or ``coupling``;
- no ``coupling`` module reaches past the public API of another object: no attribute starting with
  ``_`` (dunders aside) is read or written on anything but ``self``/``cls`` of the class it is in.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NAMEDTUPLE_API = {"_replace", "_asdict", "_fields", "_make", "_field_defaults"}


def _sources(package: str):
    return sorted((ROOT / package).rglob("*.py"))


def _imported_roots(tree: ast.AST) -> set[str]:
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


@pytest.mark.parametrize("package, forbidden", [("taichi_dem", {"mechanism", "coupling"}),
                                                ("mechanism", {"taichi_dem", "coupling"})])
def test_lower_packages_do_not_import_upwards(package, forbidden):
    bad = []
    for path in _sources(package):
        roots = _imported_roots(ast.parse(path.read_text(), str(path)))
        bad += [f"{path.relative_to(ROOT)} imports {r}" for r in sorted(roots & forbidden)]
    assert not bad, bad


def private_accesses(source: str, filename: str = "<src>") -> list[str]:
    """``obj._name`` where ``obj`` is not ``self``/``cls`` (dunders and the public API of
    ``typing.NamedTuple`` -- ``_replace``, ``_asdict``, ``_fields``, ``_make`` -- aside)."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if not isinstance(node, ast.Attribute):
            continue
        name = node.attr
        if not name.startswith("_") or (name.startswith("__") and name.endswith("__")):
            continue
        if name in NAMEDTUPLE_API:
            continue
        base = node.value
        if isinstance(base, ast.Name) and base.id in ("self", "cls"):
            continue
        if isinstance(base, ast.Call) and isinstance(base.func, ast.Name) and base.func.id == "super":
            continue
        found.append((node.lineno, f"{filename}:{node.lineno}: .{name}"))
    return [text for _, text in sorted(set(found))]


def test_the_scanner_finds_a_private_access():
    # the check below must be able to fail
    assert private_accesses("sim._grid[0]\nx = body._rec\n") == ["<src>:1: ._grid", "<src>:2: ._rec"]
    assert private_accesses("self._x = 1\ncls._y\nsuper()._z()\nobj.__class__\np._replace(x=1)\n") == []


def test_coupling_touches_no_private_attribute_of_other_objects():
    bad = []
    for path in _sources("coupling"):
        bad += private_accesses(path.read_text(), str(path.relative_to(ROOT)))
    assert not bad, "\n".join(bad)
