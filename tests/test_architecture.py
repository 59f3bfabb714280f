"""The package layout holds: no import cycle among the project's modules, each library
package imports only what docs/architecture.md allows, and nothing edits the import search path."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("learner", "sim", "recording", "experiments", "benchmarks")
ALLOWED = {  # package -> the project's packages it may import (docs/architecture.md)
    "learner": set(),
    "sim": set(),
    "recording": {"learner"},
    "experiments": {"learner", "sim", "recording"},
    "benchmarks": {"learner", "sim", "recording", "experiments", "benchmarks"},
}
FORBIDDEN_THIRD_PARTY = {"learner": {"mujoco", "dm_control", "gymnasium"}}


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {
        module_name(path): path for package in PACKAGES for path in (ROOT / package).rglob("*.py")
    }


def runtime_nodes(tree: ast.AST):
    """Every node of ``tree`` but those under ``if TYPE_CHECKING:`` (never imported at run time)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            checking = isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test)
            stack.extend(child.orelse if checking else [child])


def imported_names(path: Path, name: str, type_only: bool = False) -> set[str]:
    """Every module ``path`` imports at run time, at any depth (function-level imports count);
    with ``type_only`` also those imported only for type checking."""
    found = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree) if type_only else runtime_nodes(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return found


def import_graph(type_only: bool = False) -> dict[str, set[str]]:
    modules = project_modules()
    return {
        name: {
            other for other in imported_names(path, name, type_only) if other in modules and other != name
        }
        for name, path in modules.items()
    }


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found, counter = {}, {}, [], set(), [], [0]

    def visit(node):
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)
        for other in graph[node]:
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_the_checks_see_a_cycle_and_an_edge():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    source = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import x\nelse:\n    import y\n"
    names = {n.names[0].name for n in runtime_nodes(ast.parse(source)) if isinstance(n, ast.Import)}
    assert names == {"y"}
    graph = import_graph()
    assert "learner.tree" in graph["learner.agent"]
    assert "experiments.epuck" in graph["experiments.train_epuck"]


def test_no_import_cycle_among_the_project_modules():
    """Not even through imports made only for type checking: a type both modules need
    belongs where both can import it."""
    assert cycles(import_graph(type_only=True)) == []


@pytest.mark.parametrize("package", PACKAGES)
def test_each_package_imports_only_what_the_layering_allows(package):
    modules = project_modules()
    wrong = {}
    for name, path in modules.items():
        if name.split(".")[0] != package:
            continue
        for other in imported_names(path, name):
            top = other.split(".")[0]
            allowed = ALLOWED[package] | {package}
            if (top in PACKAGES and top not in allowed) or top in FORBIDDEN_THIRD_PARTY.get(package, ()):
                wrong.setdefault(name, set()).add(other)
    assert wrong == {}


def test_nothing_edits_the_import_search_path():
    needle = "sys." + "path"  # spelled apart, so that a grep of the tree finds nothing here either
    editing = [
        str(path.relative_to(ROOT))
        for path in ROOT.rglob("*.py")
        if not {"build", ".git"} & set(path.relative_to(ROOT).parts) and needle in path.read_text()
    ]
    assert editing == []


def test_every_command_is_installed_and_has_its_script():
    import tomllib

    from experiments.commands import COMMANDS

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {f"saccade-{name}": f"experiments.commands:{module}" for name, module in COMMANDS.items()}
    for module in COMMANDS.values():
        assert f'run("{module}")' in (ROOT / "scripts" / f"{module}.py").read_text()
    assert {path.stem for path in (ROOT / "scripts").glob("*.py")} == set(COMMANDS.values())
