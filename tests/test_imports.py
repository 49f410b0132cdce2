"""The import graph of src/auxfab as ``docs/module_graph.py`` draws it, and what importing a module loads.

The layers and the absence of cycles are import-linter's contracts
(``.importlinter``, ``tests/test_layers.py``, TYPE_CHECKING imports
included).  This reader draws the picture: imports are read with ``ast``,
including function-local ones and ``importlib.import_module`` with a literal
name; imports under ``if TYPE_CHECKING:`` never run and are skipped; so are
registries that build module names at run time (the CLI's commands, the
exporters, the joint kinds), which only point from a registry to its entries.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "auxfab"

def _modules(root: Path) -> dict[str, Path]:
    out = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skip


def _targets(node: ast.AST, module: str, is_package: bool) -> list[str]:
    """Absolute names a node imports (``from a import b`` gives ``a`` and ``a.b``)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = module.split(".") if is_package else module.split(".")[:-1]
            base = base[: len(base) - (node.level - 1)]
            pkg = ".".join(base + ([node.module] if node.module else []))
        else:
            pkg = node.module or ""
        return [pkg] + [f"{pkg}.{alias.name}" for alias in node.names]
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "import_module"
            and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
        return [node.args[0].value]
    return []


def import_graph(root: Path = SRC) -> dict[str, set[str]]:
    """``{module: modules it imports}`` within the package, parent packages included.

    Importing ``a.b.c`` runs ``a.b`` first, so it counts as an import of
    ``a.b`` too, except of the importer's own parent packages (already
    running) and of the top package.
    """
    mods = _modules(root)
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        skip = _type_checking_nodes(tree)
        own_parents = {".".join(mod.split(".")[:i]) for i in range(1, mod.count(".") + 2)}
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            for name in _targets(node, mod, path.name == "__init__.py"):
                parts = name.split(".")
                for i in range(2, len(parts) + 1):
                    target = ".".join(parts[:i])
                    if target in mods and target not in own_parents and target != mod:
                        graph[mod].add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle ``[a, b, ..., a]`` of the graph, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_reader_sees_local_relative_and_importlib_imports(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from .sub import b\n")
    (pkg / "sub" / "__init__.py").write_text("from . import b\n")
    (pkg / "sub" / "b.py").write_text("import importlib\nimportlib.import_module('auxfab.c')\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import a\n")
    graph = import_graph(tmp_path)
    assert graph == {"auxfab": set(), "auxfab.a": {"auxfab.sub", "auxfab.sub.b"}, "auxfab.sub": {"auxfab.sub.b"},
                     "auxfab.sub.b": {"auxfab.c"}, "auxfab.c": set()}
    assert find_cycle(graph) is None
    (pkg / "c.py").write_text("def g():\n    from .a import f\n")
    assert find_cycle(import_graph(tmp_path)) == ["auxfab.a", "auxfab.sub", "auxfab.sub.b", "auxfab.c", "auxfab.a"]


def test_importing_every_module_loads_no_heavy_library():
    # heavy imports stay inside the functions that use them: `auxfab --help` stays fast, and
    # pytest's doctest collection (which imports every module) works without the optional extras
    import subprocess
    import sys

    heavy = ["manifold3d", "build123d", "matplotlib", "ezdxf", "lib3mf", "trimesh", "dask", "skimage",
             "svgelements", "scipy", "PIL", "fontTools", "shapely", "networkx", "triangle", "lxml"]
    code = (
        "import importlib, sys\n"
        f"for name in {sorted(m for m in _modules(SRC) if not m.endswith('__main__'))!r}:\n"
        "    importlib.import_module(name)\n"
        f"print(' '.join(h for h in {heavy!r} if h in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == []
