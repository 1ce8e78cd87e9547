"""The import graph has no cycle anywhere, modules and packages alike, TYPE_CHECKING imports included.

import-linter's acyclic_siblings contract (pyproject.toml) checks siblings; a package whose ``__init__`` imports a
child that imports the package back is a cycle it does not see, so this checks every strongly connected component
of the module graph itself.
"""

import grimp

PACKAGES = ("autopilot", "sim", "gcs", "tests")


def _cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one module (iterative: the graph is deep)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    for root in sorted(graph.modules):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.find_modules_directly_imported_by(w)))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return found


def test_no_import_cycle_anywhere():
    graph = grimp.build_graph(*PACKAGES, exclude_type_checking_imports=False)
    assert len(graph.modules) > 100
    assert _cycles(graph) == []


def test_the_check_finds_a_cycle():
    graph = grimp.ImportGraph()
    for a, b in (("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.c", "p.d")):
        graph.add_import(importer=a, imported=b)
    assert _cycles(graph) == [["p.a", "p.b", "p.c"]]


def test_no_test_module_imports_another():
    """Shared helpers and fixtures live in tests/support (and conftest.py); a test file is nobody's library."""
    graph = grimp.build_graph("tests", exclude_type_checking_imports=False)
    tests = {mod for mod in graph.modules if mod.rsplit(".", 1)[-1].startswith("test_")}
    assert len(tests) > 50
    offenders = sorted((importer, mod) for mod in tests for importer in graph.find_modules_that_directly_import(mod))
    assert offenders == []
