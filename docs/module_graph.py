"""Draw the import graph of src/auxfab as docs/module-graph.png (run: python docs/module_graph.py).

The graph is read from the code by ``tests/test_imports.py`` (function-local
and ``importlib`` imports included).  Layout without graphviz: a module sits
one row above the deepest module it imports, so every arrow points down (there
is no cycle: import-linter's contracts in ``.importlinter``); each box is
coloured by its layer (core, io, mechanism, design, fab, the application).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Box colour of each layer, bottom to top.
COLOURS = {"core": "#eaf2f8", "io": "#e8f8f5", "mechanism": "#fef9e7", "design": "#f5eef8", "fab": "#fdedec",
           "app": "#f2f3f4"}
NAMES = {"core": "blue", "io": "green", "mechanism": "yellow", "design": "violet", "fab": "red", "app": "grey"}
LAYERS = list(COLOURS)
#: Boxes in a row beyond which the row's names are staggered.
CROWDED = 8


def layer_of(module: str) -> str:
    """The layer of ``auxfab.<layer>...``; the application for the rest (and the package itself)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in COLOURS else "app"


def layers(graph: dict[str, set[str]]) -> dict[str, int]:
    """Row of every module: 0 for modules importing nothing inside the package."""
    depth: dict[str, int] = {}

    def visit(node: str) -> int:
        if node not in depth:
            depth[node] = 0  # guards a cycle (import-linter refuses one)
            depth[node] = 1 + max((visit(n) for n in graph[node]), default=-1)
        return depth[node]

    for node in graph:
        visit(node)
    return depth


def main(out: Path = ROOT / "docs" / "module-graph.png") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sys.path.insert(0, str(ROOT / "tests"))
    from test_imports import import_graph

    graph = import_graph()
    depth = layers(graph)
    rows: dict[int, list[str]] = {}
    for mod in sorted(graph, key=lambda m: (LAYERS.index(layer_of(m)), m)):  # a row's boxes grouped by layer
        rows.setdefault(depth[mod], []).append(mod)
    pos = {}
    for level, mods in rows.items():
        for i, mod in enumerate(mods):
            # a crowded row alternates its boxes a little up and down, so neighbouring names do not overlap
            lift = (0.22 if i % 2 else -0.22) if len(mods) > CROWDED else 0.0
            pos[mod] = ((i + 0.5) / len(mods), level + lift)
    fig, ax = plt.subplots(figsize=(18, 1.3 * (max(rows) + 1) + 1))
    for mod, targets in graph.items():
        for t in targets:
            (x0, y0), (x1, y1) = pos[mod], pos[t]
            ax.annotate("", xy=(x1, y1 + 0.12), xytext=(x0, y0 - 0.12),
                        arrowprops={"arrowstyle": "->", "lw": 0.5, "alpha": 0.3, "color": "#34495e"})
    for mod, (x, y) in pos.items():
        name = mod.removeprefix("auxfab.") if mod != "auxfab" else "auxfab"
        ax.text(x, y, name, ha="center", va="center", fontsize=7,
                bbox={"boxstyle": "round,pad=0.25", "fc": COLOURS[layer_of(mod)], "ec": "#7f8c8d", "lw": 0.6})
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.6, max(rows) + 0.6)
    ax.axis("off")
    key = ", ".join(f"{k} {v}" for k, v in NAMES.items())
    ax.set_title(f"auxfab import graph (arrows: imports; each module sits above what it imports; {key})", fontsize=10)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"{out.relative_to(ROOT)}: {len(graph)} modules, {sum(map(len, graph.values()))} imports, "
          f"{max(rows) + 1} rows")


if __name__ == "__main__":
    main()
