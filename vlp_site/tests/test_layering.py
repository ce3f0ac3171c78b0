"""Nothing imports upwards (docs/architecture.md, "Layering").

The packages form a stack, lowest first: ``vlp_site`` (settings helpers, the API
plumbing, the trace, MQTT), ``nodes`` (inventory, network servers), ``configs``
(codec, configurations, delivery), ``detection`` (frames, fingerprints,
localisation), ``portal`` (the web pages), ``simulator`` (the virtual testbed, which stands in for the lab).
A module may import its own package and the packages below it, never one above,
and no two modules may import each other, even through others or inside a
function. These tests read every import statement with ``ast`` (function-level
ones included), so a lazy ``import`` inside a function does not hide a cycle.

Tests and migrations are left out: tests put the layers together, and
migrations name the models they depend on.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LAYERS = ["vlp_site", "nodes", "configs", "detection", "portal", "simulator"]

# The wiring of the project: Django and Celery must name the apps. Today they do so
# through strings (INSTALLED_APPS, include("nodes.api.urls")), not imports; these
# modules may import them if they ever need to.
WIRING = {"vlp_site.settings", "vlp_site.urls", "vlp_site.asgi", "vlp_site.celery"}

# Known upward imports, each (importing module, imported package); none today. An entry
# that no longer matches an import fails the test, so the list only shrinks.
KNOWN_UPWARD_IMPORTS: set[tuple[str, str]] = set()


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def platform_modules() -> dict[str, Path]:
    modules = {}
    for package in LAYERS:
        for path in sorted((ROOT / package).rglob("*.py")):
            if {"tests", "migrations"} & set(path.relative_to(ROOT).parts):
                continue
            modules[module_name(path)] = path
    return modules


def imported_names(path: Path, name: str) -> set[str]:
    """Every module name an import statement of the file names, wherever it stands."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module
            names.add(module)
            # ``from package import module`` imports the submodule.
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def import_graph() -> dict[str, set[str]]:
    """Module → the platform modules it imports (a submodule's import of its own
    packages, which Python does anyway, left out)."""
    modules = platform_modules()
    graph = {}
    for name, path in modules.items():
        targets = {target for target in imported_names(path, name) if target in modules}
        graph[name] = {t for t in targets if t != name and not name.startswith(t + ".")}
    return graph


def layer(module: str) -> int:
    return LAYERS.index(module.split(".")[0])


def upward_imports(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    return {
        (module, target.split(".")[0])
        for module, targets in graph.items()
        if module not in WIRING
        for target in targets
        if layer(target) > layer(module)
    }


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(module):
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for target in sorted(graph[module]):
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in on_stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == module:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for module in sorted(graph):
        if module not in index:
            visit(module)
    return found


def test_no_package_imports_one_above_it():
    upward = upward_imports(import_graph())
    assert upward - KNOWN_UPWARD_IMPORTS == set(), "an import upwards; see docs/architecture.md, 'Layering'"


def test_every_known_upward_import_still_exists():
    # Once an import on the list is gone, its entry goes too: the list never hides a new one.
    assert KNOWN_UPWARD_IMPORTS - upward_imports(import_graph()) == set()


def test_no_two_modules_import_each_other():
    assert cycles(import_graph()) == []


def test_the_checks_see_imports_inside_functions_and_relative_ones(tmp_path):
    # The reader itself: a lazy import and a relative one both count.
    source = tmp_path / "services.py"
    source.write_text("from . import models\n\ndef later():\n    from detection.tasks import run\n")
    assert imported_names(source, "detection.services") >= {"detection.models", "detection.tasks"}
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert upward_imports({"nodes.x": {"configs.y"}, "configs.y": {"nodes.x"}}) == {("nodes.x", "configs")}
