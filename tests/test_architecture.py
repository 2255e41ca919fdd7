"""The package's import graph: no circle anywhere, and every import points down the layer table.

The graph is built from the sources (``ast``), not by importing them: every ``import``
and ``from ... import`` statement of every module under ``src/dualquat`` counts,
whether at module level, inside a function or under ``if TYPE_CHECKING`` (an import
moved into a function to hide a circle is still a circle).  The layers, bottom first,
are in ``tests/import_layers.toml`` beside this file; a module may import from its own
layer and from lower ones only, and every module must be placed in a layer.
"""

from __future__ import annotations

import ast
import fnmatch
import tomllib
from collections.abc import Iterable
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "dualquat"
LAYERS_FILE = Path(__file__).resolve().with_name("import_layers.toml")

Graph = dict[str, set[str]]


def module_name(path: Path, root: Path = SRC) -> str:
    """``dualquat.handeye.model.noise`` for ``src/dualquat/handeye/model/noise.py`` (a package is its ``__init__``)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(module: str, is_package: bool, tree: ast.AST, known: set[str]) -> set[str]:
    """The modules of the package that `module`'s import statements name, at any depth of the tree."""
    package = module if is_package else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names if alias.name.split(".")[0] == PACKAGE)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                full = ".".join(base + ([node.module] if node.module else []))
            else:
                full = node.module or ""
            if full.split(".")[0] != PACKAGE:
                continue
            # ``from pkg import name``: the submodule pkg.name if there is one, else pkg
            # itself (a module without a source here is a compiled one).
            for alias in node.names:
                sub = f"{full}.{alias.name}"
                out.add(sub if sub in known else full)
    return out


def build_graph(root: Path = SRC) -> Graph:
    """The import graph of every module of the package under `root`."""
    files = sorted((root / PACKAGE).rglob("*.py"))
    known = {module_name(f, root) for f in files}
    graph: Graph = {}
    for f in files:
        name = module_name(f, root)
        tree = ast.parse(f.read_text(encoding="utf-8"), filename=str(f))
        graph[name] = imports_of(name, f.name == "__init__.py", tree, known)
    for targets in list(graph.values()):
        for t in targets:
            graph.setdefault(t, set())  # compiled modules (no source here)
    return graph


def cycles(graph: Graph) -> list[list[str]]:
    """The strongly connected components with a circle (Tarjan), each sorted; self-imports included."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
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
            if len(component) > 1 or v in graph[v]:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def load_layers(path: Path = LAYERS_FILE) -> list[tuple[str, list[str]]]:
    """``(name, patterns)`` of every layer, bottom first."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    return [(layer["name"], list(layer["modules"])) for layer in data["layer"]]


def layer_of(module: str, layers: list[tuple[str, list[str]]]) -> list[int]:
    """The indices of the layers whose patterns match `module` (exactly one for a placed module)."""
    return [i for i, (_, patterns) in enumerate(layers) if any(fnmatch.fnmatchcase(module, p) for p in patterns)]


def upward_imports(graph: Graph, layers: list[tuple[str, list[str]]]) -> list[str]:
    """Every edge from a module to a module of a higher layer, as readable lines."""
    bad = []
    for source in sorted(graph):
        (mine,) = layer_of(source, layers)
        for target in sorted(graph[source]):
            (theirs,) = layer_of(target, layers)
            if theirs > mine:
                bad.append(f"{source} ({layers[mine][0]}) imports {target} ({layers[theirs][0]})")
    return bad


# -- the package ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def graph() -> Graph:
    return build_graph()


def test_the_graph_covers_the_package(graph: Graph) -> None:
    assert "dualquat.handeye.api" in graph and "dualquat.handeye.model.refine" in graph
    # A module-level import and a function-level one (the CLI imports lazily) are both seen.
    assert "dualquat.handeye.model.noise" in graph["dualquat.handeye.model.refine"]
    assert "dualquat.handeye.api" in graph["dualquat.handeye"]
    assert "dualquat.report" in graph["dualquat.cli"]
    assert "dualquat._core._kernels" in graph["dualquat._core"]


def test_every_module_is_in_exactly_one_layer(graph: Graph) -> None:
    layers = load_layers()
    unplaced = [m for m in sorted(graph) if len(layer_of(m, layers)) != 1]
    assert not unplaced, f"modules in no layer or in several (edit {LAYERS_FILE.name}): {unplaced}"


def test_no_import_circle(graph: Graph) -> None:
    assert cycles(graph) == []


def test_imports_point_down_the_layers(graph: Graph) -> None:
    assert upward_imports(graph, load_layers()) == []


# -- the checker itself --------------------------------------------------------------


def _tree(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / PACKAGE / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


def _edges(graph: Graph, names: Iterable[str]) -> dict[str, set[str]]:
    return {n: graph[n] for n in names}


def test_checker_resolves_relative_and_function_level_imports(tmp_path: Path) -> None:
    root = _tree(
        tmp_path,
        {
            "__init__.py": "from . import low\n",
            "low.py": "import numpy\n",
            "pkg/__init__.py": "from .inner import f\n",
            "pkg/inner.py": "from .. import low\nfrom ..low import thing\n\ndef f():\n    from . import other\n",
            "pkg/other.py": "import dualquat.low as low\n",
        },
    )
    graph = build_graph(root)
    assert _edges(graph, ["dualquat", "dualquat.low", "dualquat.pkg", "dualquat.pkg.inner", "dualquat.pkg.other"]) == {
        "dualquat": {"dualquat.low"},
        "dualquat.low": set(),
        "dualquat.pkg": {"dualquat.pkg.inner"},
        "dualquat.pkg.inner": {"dualquat.low", "dualquat.pkg.other"},
        "dualquat.pkg.other": {"dualquat.low"},
    }


def test_checker_finds_a_circle_hidden_in_a_function(tmp_path: Path) -> None:
    root = _tree(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "from .b import g\n",
            "b.py": "def g():\n    from .a import h\n",
            "c.py": "from . import a\n",
        },
    )
    assert cycles(build_graph(root)) == [["dualquat.a", "dualquat.b"]]


def test_checker_finds_an_upward_import(tmp_path: Path) -> None:
    root = _tree(tmp_path, {"__init__.py": "", "low.py": "def f():\n    from .high import x\n", "high.py": ""})
    layers_file = tmp_path / "layers.toml"
    layers_file.write_text(
        '[[layer]]\nname = "low"\nmodules = ["dualquat.low", "dualquat"]\n'
        '[[layer]]\nname = "high"\nmodules = ["dualquat.high"]\n',
        encoding="utf-8",
    )
    layers = load_layers(layers_file)
    assert upward_imports(build_graph(root), layers) == ["dualquat.low (low) imports dualquat.high (high)"]
