"""The package's import structure: the import graph of python/auvftc is acyclic (module-level and
function-level imports alike), and no module imports after other code (no ``noqa: E402``)."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
import warnings
from pathlib import Path
from typing import Dict, List, Optional, Set

import pytest

PKG = Path(__file__).resolve().parents[1] / "python" / "auvftc"


def _modules() -> Dict[str, Path]:
    """Dotted module name -> file, for every .py file of the package (subpackages included)."""
    out: Dict[str, Path] = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_submodule(name: str) -> bool:
    """Whether `name` is a module of the package: a .py file, or compiled (``_core``)."""
    if name in MODULES:
        return True
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST) -> List[ast.stmt]:
    """Every import statement that runs (anywhere: module level, functions, methods), but not
    those under ``if TYPE_CHECKING:``."""
    found: List[ast.stmt] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def _targets(module: str, is_package: bool, node: ast.stmt) -> Set[str]:
    """The package modules an import statement of `module` imports."""
    out: Set[str] = set()
    if isinstance(node, ast.Import):
        for alias in node.names:
            if alias.name in MODULES:
                out.add(alias.name)
        return out
    assert isinstance(node, ast.ImportFrom)
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        target = ".".join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ""
    for alias in node.names:
        sub = f"{target}.{alias.name}"
        if _is_submodule(sub):
            if sub in MODULES:
                out.add(sub)  # a compiled module imports nothing of the package
        elif target in MODULES:
            out.add(target)
    out.discard(module)
    return out


def _graph() -> Dict[str, Set[str]]:
    graph: Dict[str, Set[str]] = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        edges: Set[str] = set()
        for node in _imports(tree):
            edges |= _targets(name, is_package, node)
        graph[name] = edges
    return graph


def _find_cycle(graph: Dict[str, Set[str]]) -> Optional[List[str]]:
    state: Dict[str, int] = {}  # 1: on the stack, 2: done
    stack: List[str] = []

    def dfs(u: str) -> Optional[List[str]]:
        state[u] = 1
        stack.append(u)
        for v in sorted(graph.get(u, ())):
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if v not in state:
                cycle = dfs(v)
                if cycle:
                    return cycle
        stack.pop()
        state[u] = 2
        return None

    for u in sorted(graph):
        if u not in state:
            cycle = dfs(u)
            if cycle:
                return cycle
    return None


def test_the_graph_sees_the_package():
    graph = _graph()
    assert {"auvftc", "auvftc.scenario", "auvftc.paper", "auvftc.named"} <= set(graph)
    assert "auvftc.scenario" in graph["auvftc.paper"]
    assert {"auvftc.scenario", "auvftc.paper"} <= graph["auvftc.named"]
    # function-level imports count: plots is imported inside auvftc.plot()
    assert "auvftc.plots" in graph["auvftc"]


def test_import_graph_is_acyclic():
    cycle = _find_cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_a_cycle_would_be_found():
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": set()}) is None


def test_scenario_knows_no_named_scenarios():
    assert not _graph()["auvftc.scenario"] & {"auvftc.paper", "auvftc.named"}


def _is_import_block(node: ast.stmt) -> bool:
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return True
    if isinstance(node, ast.If) and _is_type_checking(node):
        return all(_is_import_block(n) for n in node.body + node.orelse)
    if isinstance(node, ast.Try):
        body = node.body + [n for h in node.handlers for n in h.body] + node.orelse
        return all(_is_import_block(n) or isinstance(n, ast.Pass) for n in body)
    return False


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_import_after_code(name):
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    body = list(tree.body)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]  # the docstring
    code_seen: Optional[int] = None
    for node in body:
        if _is_import_block(node):
            assert code_seen is None, (
                f"{name}: import on line {node.lineno} after code on line {code_seen}")
        elif code_seen is None:
            code_seen = node.lineno


def test_reference_is_a_deprecated_alias_of_oracle():
    from auvftc import oracle

    sys.modules.pop("auvftc.reference", None)
    with pytest.warns(DeprecationWarning, match="auvftc.oracle"):
        ref = importlib.import_module("auvftc.reference")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for n in oracle.__all__:
            assert getattr(ref, n) is getattr(oracle, n)
    assert ref.__all__ == oracle.__all__


def test_names_resolve_through_the_installed_resolver(tmp_path):
    import auvftc
    from auvftc import named, scenario

    sc = auvftc.Scenario.from_dict({"base": "ellipse-case1", "t_final": 1.0})
    assert sc == named.resolve("ellipse-case1").replace(t_final=1.0)
    assert scenario.scenario_from("ellipse-case1") == named.scenario_from("ellipse-case1")
    p = tmp_path / "s.toml"
    p.write_text('base = "eight-case2"\nt_final = 2.0\n', encoding="utf-8")
    assert auvftc.Scenario.from_toml(p).trajectory == auvftc.FigureEight()
    # an explicit resolver wins for one call
    other = named.resolve("beaver-yaw1-eq26")
    assert scenario.scenario_from("anything", resolve=lambda _n: other) is other
    previous = scenario.set_name_resolver(None)
    try:
        with pytest.raises(auvftc.ScenarioError, match="no resolver"):
            auvftc.Scenario.from_dict({"base": "ellipse-case1"})
    finally:
        scenario.set_name_resolver(previous)
