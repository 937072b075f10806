"""Layers import downward only (plant <- wmds_service <- api) and no module import cycle.

The static check reads every ``import`` of ``plant``, ``wmds_service`` and ``api`` with
``ast``, also those inside functions (a lazy import that closes a cycle is still a cycle),
and looks for strongly connected components of the module graph. The dynamic check
imports each module of the scenario and process packages alone in a fresh interpreter,
where a cycle shows as an import of a partly initialised module.
"""

from __future__ import annotations

import ast
import sys
import textwrap
from pathlib import Path

import pytest

from wmds_service.processes import run_python

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("plant", "wmds_service", "api")  # each may import only the ones before it


def modules(root: Path, tops: tuple[str, ...] = LAYERS) -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, is a package) for every ``.py`` below ``root/<top>``."""
    out: dict[str, tuple[Path, bool]] = {}
    for top in tops:
        for path in sorted((root / top).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            out[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return out


def import_graph(mods: dict[str, tuple[Path, bool]]) -> dict[str, set[str]]:
    """Module -> the modules of ``mods`` it imports anywhere in its file.

    ``from pkg import name`` counts as an import of ``pkg.name`` where that is a module,
    else of ``pkg``; relative imports are resolved against the importing module's package.
    """
    graph: dict[str, set[str]] = {}
    for name, (path, is_pkg) in mods.items():
        package = name if is_pkg else name.rpartition(".")[0]
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    mod = ".".join([*base, *([node.module] if node.module else [])])
                else:
                    mod = node.module or ""
                for alias in node.names:
                    sub = f"{mod}.{alias.name}"
                    found.add(sub if sub in mods else mod)
        graph[name] = {m for m in found if m in mods and m != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(graph) + 100))
    try:
        for v in sorted(graph):
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return sorted(found)


def test_the_checker_finds_a_cycle_closed_by_a_lazy_import(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg import b\n")
    (pkg / "b.py").write_text(textwrap.dedent("""
        def later():
            from . import a
            from .c import thing
    """))
    (pkg / "c.py").write_text("import os\nthing = 1\n")
    graph = import_graph(modules(tmp_path, ("pkg",)))
    assert graph == {"pkg": set(), "pkg.a": {"pkg.b"}, "pkg.b": {"pkg.a", "pkg.c"},
                     "pkg.c": set()}
    assert cycles(graph) == [["pkg.a", "pkg.b"]]


def test_no_import_cycle_anywhere() -> None:
    graph = import_graph(modules(ROOT))
    assert len(graph) > 50  # the whole tree was read
    assert cycles(graph) == []


def test_layers_import_only_downward() -> None:
    graph = import_graph(modules(ROOT))
    upward = [(m, d) for m, deps in graph.items() for d in deps
              if LAYERS.index(d.split(".")[0]) > LAYERS.index(m.split(".")[0])]
    assert upward == []


ISOLATED = sorted(m for m in modules(ROOT, ("wmds_service",))
                  if m.startswith(("wmds_service.scenarios", "wmds_service.processes")))


@pytest.mark.parametrize("module", ISOLATED)
def test_each_scenario_and_process_module_imports_alone(module: str) -> None:
    proc = run_python(["-c", f"import {module}"], timeout_s=120)
    assert proc.returncode == 0, proc.stderr
