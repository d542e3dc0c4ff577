"""The package's layout: no module imports another in a circle, and none is over 500 lines;
no C++ source is over 600 lines, and each binding file is named after its area.

Imports are read from the source with ast, those inside functions included (they run too,
only later); imports under ``if TYPE_CHECKING:`` are left out (they never run).
"""

from __future__ import annotations

import ast
import pathlib
from typing import Dict, List, Set

import hybridreg

PACKAGE = pathlib.Path(hybridreg.__file__).parent
MAX_LINES = 500
GENERATED = {"_core.pyi"}  # tools/stubgen.sh writes it
ROOT = pathlib.Path(__file__).resolve().parents[1]
MAX_CPP_LINES = 600


def _modules() -> Dict[str, pathlib.Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _is_type_checking(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")
    )


def _imported(tree: ast.AST, module: str, is_package: bool, known: Set[str]) -> Set[str]:
    """The package's modules that ``module`` imports (a package's __init__ counts as one)."""
    found: Set[str] = set()

    def visit(node: ast.AST) -> None:
        if _is_type_checking(node):
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = module.split(".")
                anchor = anchor[: len(anchor) - node.level + (1 if is_package else 0)]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                # ``from hybridreg import io`` imports the module hybridreg.io; ``from
                # hybridreg import solve`` runs hybridreg/__init__.py.
                name = f"{base}.{alias.name}"
                found.add(name if name in known else base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return {name for name in found if name in known and name != module}


# Importing hybridreg.a.b also runs the __init__ of hybridreg and hybridreg.a first; those
# implied imports are not edges here (every module would then import the whole API).


def _graph() -> Dict[str, Set[str]]:
    modules = _modules()
    known = set(modules) | {"hybridreg._core"}
    graph = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        graph[name] = _imported(tree, name, path.name == "__init__.py", known)
    return graph


def _cycle(graph: Dict[str, Set[str]]) -> List[str]:
    """One import cycle as [a, b, ..., a], or [] when there is none (depth-first search)."""
    state: Dict[str, int] = {}  # 1: on the current path, 2: done
    path: List[str] = []

    def visit(node: str) -> List[str]:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        state[node] = 2
        path.pop()
        return []

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return []


def test_the_search_finds_a_cycle_and_reads_imports_as_python_does():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []
    source = (
        "from typing import TYPE_CHECKING\n"
        "from hybridreg import io, _core\n"
        "from .verdict import Finding\n"
        "if TYPE_CHECKING:\n"
        "    from hybridreg.plan import MeasurementPlan\n"
        "def f():\n"
        "    import hybridreg.study.demo\n"
    )
    known = {"hybridreg", "hybridreg._core", "hybridreg.io", "hybridreg.verdict"}
    known |= {"hybridreg.plan", "hybridreg.study.demo"}
    found = _imported(ast.parse(source), "hybridreg.dk", False, known)
    assert found == {"hybridreg._core", "hybridreg.io", "hybridreg.verdict", "hybridreg.study.demo"}
    found = _imported(ast.parse("from hybridreg import solve_pn"), "hybridreg.dk", False, known)
    assert found == {"hybridreg"}


def test_no_module_imports_in_a_circle():
    graph = _graph()
    graph["hybridreg._core"] = set()
    assert _cycle(graph) == []


def test_no_module_is_over_500_lines():
    long = {}
    for path in PACKAGE.rglob("*.py*"):
        if path.suffix in (".py", ".pyi") and path.name not in GENERATED:
            n = len(path.read_text().splitlines())
            if n > MAX_LINES:
                long[str(path.relative_to(PACKAGE))] = n
    assert long == {}


def _cpp_sources() -> List[pathlib.Path]:
    return [
        path
        for folder in ("cpp", "bench", "examples")
        for path in sorted((ROOT / folder).rglob("*"))
        if path.suffix in (".cpp", ".hpp", ".h")
    ]


def test_no_cpp_source_is_over_600_lines():
    sources = _cpp_sources()
    assert any(path.name == "pipeline.hpp" for path in sources)  # the search finds them
    long = {}
    for path in sources:
        n = len(path.read_text().splitlines())
        if n > MAX_CPP_LINES:
            long[str(path.relative_to(ROOT))] = n
    assert long == {}


def test_each_binding_file_is_named_after_its_area():
    # module.cpp calls each area's Register* (common.hpp declares them).
    named = {p.name for p in (ROOT / "cpp" / "bindings").glob("*.cpp")} - {"module.cpp"}
    assert named and all(name.endswith("_bindings.cpp") for name in named), sorted(named)


def _room(module: str) -> str:
    """The folder a module lives in: "io", "cli", "report", "study", or "" (the top level)."""
    parts = module.split(".")
    return (
        parts[1] if len(parts) > 2 or module.endswith((".io", ".cli", ".report", ".study")) else ""
    )


# What each folder may import (README, "Layout"); "" is the top level, _core included.
MAY_IMPORT = {
    "": {"", "io"},
    "io": {"", "io"},
    "report": {"", "io", "report"},
    "study": {"", "io", "report", "study"},
    "cli": {"", "io", "report", "study", "cli"},
}


def test_each_folder_imports_only_what_the_layout_allows():
    graph = _graph()
    wrong = []
    for module, deps in graph.items():
        if module in ("hybridreg", "hybridreg.__main__"):
            continue  # the public API (write_report) and python -m hybridreg (the command)
        for dep in deps:
            if _room(dep) not in MAY_IMPORT[_room(module)]:
                wrong.append(f"{module} imports {dep}")
    assert wrong == []


def test_no_function_shadows_its_module():
    # hybridreg.simulate is the function and hybridreg.simulation its module; a function
    # named like its module (the old hybridreg.report) would hide the module's name.
    import importlib

    shadowed = []
    for name in _modules():
        parent, _, leaf = name.rpartition(".")
        if parent and leaf != "__main__":
            module = importlib.import_module(name)
            if getattr(importlib.import_module(parent), leaf) is not module:
                shadowed.append(name)
    assert shadowed == []
