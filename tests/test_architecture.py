"""The package's rooms and the one way their imports go (README, "Architecture").

The imports are read from the source with :mod:`ast`, so a lazy import inside a
function counts as much as one at the top of a module.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import visionfit

PACKAGE = Path(visionfit.__file__).resolve().parent

#: Modules at the package root that every room may use and that use no room.
BASE = {"errors", "_arrays", "_pages", "_version", "_options"}

#: The rooms from the bottom up; a room may import only rooms of an earlier step.
ORDER = [
    {"geometry", "io"},
    {"fitting"},
    {"detection"},
    {"cross_check"},
    {"drawing"},
    {"experiments", "bench"},
    {"studio", "batch"},
    {"cli"},
]
RANK = {room: step for step, rooms in enumerate(ORDER) for room in rooms}

#: Everything ``visionfit`` exported before the package was split into rooms.
PUBLIC_BEFORE = [
    "Conic", "ConicError", "CrossCheck", "Detection", "Ellipse", "FitError", "FitResult", "ImageError",
    "INVARIANT_METHODS", "METHODS", "PARAMETERS", "ParameterError", "PointFileError", "RECOMMENDED_METHOD",
    "STUDY_METHODS", "VisionfitError", "crosscheck", "detect", "ellipse_points", "fit", "fit_many", "kcr_bound",
    "load_points", "perturb", "render", "rotate", "save_image", "save_points", "translate",
]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(importer: str, level: int, module: str | None) -> str:
    if not level:
        return module or ""
    base = importer.split(".")
    if not _is_package(importer):
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def imported_modules(importer: str) -> set[str]:
    """The visionfit modules that importing ``importer`` makes Python import (its
    own package's ``__init__`` files aside: they are already running)."""
    found = set()
    for node in ast.walk(ast.parse(MODULES[importer].read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(importer, node.level, node.module)
            targets = [base] + [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES]
        else:
            continue
        for target in targets:
            if target in MODULES:
                found.add(target)
                found.update(a for a in _ancestors(target) if a in MODULES)
    own = set(_ancestors(importer)) | ({importer} if _is_package(importer) else set())
    return found - own - {importer}


def room_of(module: str) -> str | None:
    """The room of a module, 'base' for the shared root modules, None for the package itself."""
    parts = module.split(".")
    if len(parts) == 1 or parts[1] in ("__main__",):
        return None
    return "base" if parts[1] in BASE else parts[1]


def declared_rooms(room: str) -> set[str]:
    """The rooms a room's docstring says it may import ('Rooms it may import: a, b.')."""
    module = f"visionfit.{room}"
    doc = ast.get_docstring(ast.parse(MODULES[module].read_text(encoding="utf-8"))) or ""
    match = re.search(r"Rooms it may import: ([^.(]*)", doc)
    assert match, f"{MODULES[module]}: its docstring does not say which rooms it may import"
    words = {w.strip() for w in match.group(1).split(",")}
    return set() if words == {"none"} else words


ROOMS = sorted({room_of(m) for m in MODULES} - {None, "base"})


def test_every_room_is_in_the_order_and_nothing_else_sits_at_the_root():
    assert set(ROOMS) <= set(RANK), f"rooms not in the architecture's order: {set(ROOMS) - set(RANK)}"
    assert set(RANK) == set(ROOMS), f"rooms of the order that are missing: {set(RANK) - set(ROOMS)}"


@pytest.mark.parametrize("room", ROOMS)
def test_a_room_declares_only_rooms_below_it(room):
    for other in declared_rooms(room):
        assert other in RANK, f"{room} declares an unknown room {other!r}"
        assert RANK[other] < RANK[room], f"{room} may not import {other}: it is not below {room}"


@pytest.mark.parametrize("room", ROOMS)
def test_a_room_imports_only_what_it_declares(room):
    allowed = declared_rooms(room) | {room, "base"}
    wrong = sorted(
        (module, target)
        for module in MODULES if room_of(module) == room
        for target in imported_modules(module)
        if room_of(target) not in allowed
    )
    assert not wrong, f"{room} imports rooms it may not: " + ", ".join(f"{m} -> {t}" for m, t in wrong)


def test_the_base_modules_import_no_room():
    for module in MODULES:
        if room_of(module) == "base":
            assert not imported_modules(module), f"{module} imports {imported_modules(module)}"


def test_nothing_inside_imports_the_whole_package():
    for module in MODULES:
        if room_of(module) is not None:
            assert "visionfit" not in imported_modules(module), f"{module} imports the package's __init__"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_two_modules_import_each_other():
    graph = {m: imported_modules(m) for m in MODULES}
    assert not _cycles(graph)


def test_the_cycle_check_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_module_is_much_over_500_lines():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500}
    assert not long, long


def test_the_public_api_keeps_every_name_it_had():
    missing = [name for name in PUBLIC_BEFORE if name not in visionfit.__all__ or not hasattr(visionfit, name)]
    assert not missing
    assert all(hasattr(visionfit, name) for name in visionfit.__all__)
