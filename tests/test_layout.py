"""The workspace's shape: packages by role, no import circles, files a reader can take in.

* ``furuta_bench`` holds its bench node and sequencer at the top and everything else in
  subpackages by role, each saying in its docstring what belongs there;
* no import cycle among the project's modules, counting imports inside functions;
* no file under src/ or tools/ over 650 lines, no node file over 150;
* README.md at most 300 lines, and docs/ describe the product as it is (no account of sessions).
"""

from __future__ import annotations

import ast
import pathlib
import re

import pytest
from conftest import WORKSPACE

SRC = WORKSPACE / 'src'
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / p.name / '__init__.py').is_file())


def project_modules() -> dict[str, pathlib.Path]:
    """Dotted name -> source file of every module of the Python packages under src/."""
    modules = {}
    for package in PACKAGES:
        root = SRC / package
        for path in sorted((root / package).rglob('*.py')):
            parts = path.relative_to(root).with_suffix('').parts
            name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
            modules[name] = path
    return modules


def imported_modules(name: str, path: pathlib.Path, modules: dict[str, pathlib.Path]) -> set[str]:
    """Project modules that importing ``name`` may execute.

    Every import statement in the file counts (module level or inside a function), and so do the
    packages above each target.
    """
    is_package = path.name == '__init__.py'
    here = name if is_package else name.rpartition('.')[0]
    targets: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split('.')
                base = base[:len(base) - (node.level - 1)]
                module = '.'.join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ''
            targets.add(module)
            targets.update(f'{module}.{alias.name}' for alias in node.names)
    found = set()
    for target in targets:
        parts = target.split('.')
        for i in range(1, len(parts) + 1):  # importing a.b.c runs a, a.b and a.b.c
            candidate = '.'.join(parts[:i])
            if candidate in modules and candidate != name:
                found.add(candidate)
    return found


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []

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
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    modules = project_modules()
    return {name: imported_modules(name, path, modules) for name, path in modules.items()}


def test_there_are_no_import_cycles() -> None:
    """No set of the project's modules imports itself round, not even through a function."""
    graph = import_graph()
    assert len(graph) > 60  # the scan saw the packages
    assert import_cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle() -> None:
    """The checker itself: a two-module circle and a three-module circle are reported."""
    graph = {'a': {'b'}, 'b': {'a'}, 'c': {'d'}, 'd': {'e'}, 'e': {'c'}, 'f': {'a'}}
    assert import_cycles(graph) == [['a', 'b'], ['c', 'd', 'e']]


def test_imports_inside_functions_count() -> None:
    """A lazy import is an edge: the test sees the bench's own lazy imports."""
    graph = import_graph()
    # cli.bag imports the recorder only when recording (rclpy stays out of `furuta --help`)
    assert 'furuta_bench.bags.recorder_node' in graph['furuta_bench.cli.bag']


def test_furuta_bench_is_split_by_role() -> None:
    """At the top only the nodes (bench, composed graph) and the sequencer; subpackages say what they hold."""
    root = SRC / 'furuta_bench' / 'furuta_bench'
    top = sorted(p.name for p in root.glob('*.py'))
    assert top == ['__init__.py', 'bench_node.py', 'composed_graph_node.py', 'sequencer.py']
    subpackages = sorted(p.parent.name for p in root.glob('*/__init__.py'))
    assert subpackages == ['analysis', 'bags', 'cli', 'display', 'faults', 'launching', 'sim']
    for name in subpackages:
        doc = ast.get_docstring(ast.parse((root / name / '__init__.py').read_text()))
        assert doc and len(doc.split()) > 10, f'{name}/__init__.py says what belongs there'


def source_files() -> list[pathlib.Path]:
    """Python files under src/ and tools/."""
    return sorted([*SRC.rglob('*.py'), *(WORKSPACE / 'tools').rglob('*.py')])


@pytest.mark.parametrize('path', source_files(), ids=lambda p: str(p.relative_to(WORKSPACE)))
def test_no_file_is_too_long(path: pathlib.Path) -> None:
    """At most 650 lines a file, 150 for a node (an adapter over the cores)."""
    lines = len(path.read_text().splitlines())
    limit = 150 if path.name.endswith('_node.py') else 650
    assert lines <= limit, f'{path.relative_to(WORKSPACE)}: {lines} lines > {limit}'


def test_the_readme_is_for_a_user() -> None:
    """README.md at most 300 lines; README and docs/ describe the product, not its history."""
    readme = WORKSPACE / 'README.md'
    assert len(readme.read_text().splitlines()) <= 300
    for path in [readme, *sorted((WORKSPACE / 'docs').rglob('*.md'))]:
        hits = [i + 1 for i, line in enumerate(path.read_text().splitlines())
                if re.search(r'session', line, re.IGNORECASE)]
        assert hits == [], f'{path.relative_to(WORKSPACE)} lines {hits} mention a session'


def test_every_docs_page_is_linked_from_the_readme() -> None:
    """A reader finds every docs/ page from the README."""
    readme = (WORKSPACE / 'README.md').read_text()
    for path in sorted((WORKSPACE / 'docs').glob('*.md')):
        assert f'docs/{path.name}' in readme, f'README.md does not link docs/{path.name}'
