"""Code shape: no function in src/auxfab is longer than 80 lines (STYLE: functions <= 80 lines)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "auxfab"
MAX_LINES = 80

#: Functions still too long; each entry is ``(path relative to src/auxfab, function name)``.
#: Shorten the function and delete its entry: the test fails on entries that are no longer needed.
ALLOWED: set[tuple[str, str]] = set()


def function_lengths(root: Path = SRC) -> dict[tuple[str, str], int]:
    """``{(file, qualified name): lines}`` of every function and method, nested ones included."""
    out: dict[tuple[str, str], int] = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()

        def visit(node: ast.AST, prefix: str, rel: str = rel) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    name = prefix + child.name
                    if not isinstance(child, ast.ClassDef):
                        # decorators count: they are part of what a reader has to take in
                        first = min([child.lineno] + [d.lineno for d in child.decorator_list])
                        out[(rel, name)] = child.end_lineno - first + 1
                    visit(child, name + ".", rel)
                else:
                    visit(child, prefix, rel)

        visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)), "")
    return out


def test_the_measure_counts_a_function_from_its_decorator_to_its_last_line(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(79))
    (tmp_path / "m.py").write_text(f"@staticmethod\ndef f():\n{body}\n\nclass C:\n    def g(self):\n        pass\n")
    assert function_lengths(tmp_path) == {("m.py", "f"): 81, ("m.py", "C.g"): 2}


def test_no_function_is_longer_than_80_lines():
    lengths = function_lengths()
    assert len(lengths) > 200  # the walk found the package
    too_long = {key: n for key, n in lengths.items() if n > MAX_LINES and key not in ALLOWED}
    assert not too_long, f"functions over {MAX_LINES} lines (split them into named steps): {too_long}"


def test_the_allow_list_holds_only_functions_that_are_still_too_long():
    lengths = function_lengths()
    stale = {key for key in ALLOWED if lengths.get(key, 0) <= MAX_LINES}
    assert not stale, f"shortened or gone, delete from ALLOWED: {sorted(stale)}"


def test_no_module_is_longer_than_600_lines_and_the_pipeline_reads_on_a_few_screens():
    """A module that does several jobs is split (issue 27); ``pipeline.py`` is the stages and no more."""
    lengths = {p.relative_to(SRC).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
               for p in SRC.rglob("*.py")}
    assert len(lengths) > 100  # the walk found the package
    assert not {m: n for m, n in lengths.items() if n > 600}, "modules over 600 lines: split them by job"
    assert lengths["pipeline.py"] <= 400, lengths["pipeline.py"]
