"""The source tree's structure: who may import whom, no import cycles between packages, small files.

Imports are read with ``ast`` from every source file, in every form: ``import x``, ``from x import y``
(relative ones resolved), at module level or inside functions, and ``importlib.import_module`` /
``__import__`` with a literal (or f-string) module name.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Folders of our Python sources.
SOURCE_DIRS = ("ringseg", "twin", "viewer", "urdf", "benchmarks", "tests")
#: Top-level packages besides ringseg's subpackages (found on disk).
TOP_PACKAGES = ("twin", "viewer")
MAX_LINES = 400
#: Files of ours exempt from the line limit, with the reason. meshcat's bundled ``main.min.js`` is
#: read from the installed meshcat package, not kept here, so nothing vendored needs a place yet.
EXEMPT: dict[str, str] = {}


def _python_files(*dirs: str) -> list[Path]:
    out = []
    for d in dirs:
        out += [p for p in sorted((ROOT / d).rglob("*.py")) if "__pycache__" not in p.parts]
    return out


def module_name(path: Path) -> str:
    """``ringseg/io/scene.py`` -> ``ringseg.io.scene``; a package's ``__init__.py`` -> the package."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _literal_prefix(node: ast.expr) -> str | None:
    """The module name of an ``import_module`` argument: a string, or an f-string's constant start."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
        return str(node.values[0].value).rstrip(".") or None
    return None


def imports(path: Path) -> Iterator[tuple[int, str]]:
    """(line, imported dotted name) of every import in ``path``; ``from m import a`` gives ``m`` and
    ``m.a`` (``a`` may be a module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module_name(path) if path.name == "__init__.py" else module_name(path).rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            if base:
                yield node.lineno, base
            for alias in node.names:
                yield node.lineno, f"{base}.{alias.name}" if base else alias.name
        elif isinstance(node, ast.Call) and node.args:
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
            if name in ("import_module", "__import__"):
                target = _literal_prefix(node.args[0])
                if target:
                    yield node.lineno, target


def packages() -> list[str]:
    """The packages the cycle check knows: ``ringseg`` (its top-level modules), each subpackage of
    ``ringseg`` found on disk, ``twin`` and ``viewer``."""
    subs = sorted(f"ringseg.{p.parent.name}" for p in (ROOT / "ringseg").glob("*/__init__.py"))
    return ["ringseg", *subs, *TOP_PACKAGES]


def package_of(name: str, known: list[str]) -> str | None:
    """The longest known package that ``name`` (a dotted module or attribute name) lies in."""
    hits = [p for p in known if name == p or name.startswith(p + ".")]
    return max(hits, key=len) if hits else None


def _where(path: Path, line: int) -> str:
    return f"{path.relative_to(ROOT)}:{line}"


def offending_imports(files: list[Path], forbidden: list[str]) -> list[str]:
    """``file:line imports name`` for each import statement of ``files`` reaching into a package of
    ``forbidden`` (one line a statement)."""
    found: dict[str, str] = {}
    for p in files:
        for line, name in imports(p):
            if package_of(name, forbidden):
                where = _where(p, line)
                found[where] = min(found.get(where, name), name, key=len)
    return [f"{w} imports {n}" for w, n in found.items()]


def test_the_core_never_imports_the_twin_or_the_viewer():
    core = [p for p in _python_files("ringseg") if p.relative_to(ROOT / "ringseg").parts[0] != "cli"]
    bad = offending_imports(core, list(TOP_PACKAGES))
    assert not bad, "ringseg outside ringseg.cli imports twin/viewer:\n" + "\n".join(bad)


def test_benchmarks_never_import_the_command_line():
    bad = offending_imports(_python_files("benchmarks"), ["ringseg.cli"])
    assert not bad, "benchmarks import ringseg.cli (use the library):\n" + "\n".join(bad)


def test_only_tests_import_the_synthetic_scene_helper():
    bad = offending_imports(_python_files(*(d for d in SOURCE_DIRS if d != "tests")), ["synthetic_scene", "tests"])
    assert not bad, "non-test code imports a test helper:\n" + "\n".join(bad)


def import_graph() -> dict[str, dict[str, str]]:
    """Package -> imported package -> one place that imports it (file:line), every import counted."""
    known = packages()
    graph: dict[str, dict[str, str]] = {p: {} for p in known}
    for path in _python_files("ringseg", *TOP_PACKAGES):
        src = package_of(module_name(path), known)
        for line, name in imports(path):
            dst = package_of(name, known)
            if src and dst and dst != src:
                graph[src].setdefault(dst, _where(path, line))
    return graph


def find_cycle(graph: dict[str, dict[str, str]]) -> list[str] | None:
    """One cycle of ``graph`` as [a, b, ..., a], or None (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, {})):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start)):
            return found
    return None


def test_cycle_search_finds_and_names_a_cycle():
    g = {"a": {"b": "x.py:1"}, "b": {"c": "y.py:2"}, "c": {"a": "z.py:3"}, "d": {"a": "w.py:4"}}
    assert find_cycle(g) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b": ""}, "b": {}, "c": {"a": ""}}) is None


def test_the_import_graph_sees_every_package_and_import_form():
    known = packages()
    assert {"ringseg.core", "ringseg.io", "ringseg.cli", "ringseg.perception", "twin", "viewer"} <= set(known)
    f = ROOT / "ringseg" / "cli" / "__init__.py"  # imports its subcommands by import_module(f"...")
    assert any(name == "ringseg.cli" for _, name in imports(f))
    g = import_graph()
    assert "twin" in g["ringseg.cli"] and "ringseg.core" in g["twin"]


def test_no_import_cycle_between_packages():
    g = import_graph()
    cycle = find_cycle(g)
    if cycle:
        steps = [f"  {a} -> {b} ({g[a][b]})" for a, b in zip(cycle, cycle[1:])]
        pytest.fail("import cycle " + " -> ".join(cycle) + ":\n" + "\n".join(steps))


def _our_sources() -> list[Path]:
    files = [p for d in SOURCE_DIRS for p in (ROOT / d).rglob("*.py") if "__pycache__" not in p.parts]
    for pattern in ("*.js", "*.css", "*.html"):
        files += (ROOT / "viewer" / "assets").glob(pattern)
    return sorted(files)


def test_exemptions_name_files_that_exist():
    assert all((ROOT / f).is_file() and why for f, why in EXEMPT.items())


def test_no_source_file_over_the_line_limit():
    sources = _our_sources()
    assert any(p.suffix == ".js" for p in sources) and len(sources) > 100
    long = {str(p.relative_to(ROOT)): n for p in sources
            if str(p.relative_to(ROOT)) not in EXEMPT
            and (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"files over {MAX_LINES} lines (split them by job): {long}"
