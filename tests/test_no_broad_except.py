"""No broad ``except`` inside the library (issue 26): a bug must not turn into a silently different answer.

A handler of ``Exception`` or ``BaseException`` (alone or in a tuple) or a bare ``except:`` is allowed
only

* at a boundary where it becomes the internal-error report: the CLI (``cli.py``), the server
  (``server/app.py``, ``server/jobs.py``) and a sweep's point (``sweep/executors.py``, whose row
  says ``internal error: ...`` while the other points go on), or
* anywhere as clean-up whose last statement is a bare ``raise`` (the exception goes on unchanged).

The scan reads the source with :mod:`ast`, so comments and strings cannot hide or fake a handler.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import auxfab

PACKAGE = Path(auxfab.__file__).parent
#: Modules (relative to the package) where a broad handler is the internal-error report.
BOUNDARIES = {"cli.py", "server/app.py", "server/jobs.py", "sweep/executors.py"}
BROAD = {"Exception", "BaseException"}


def _names(node: ast.expr | None) -> list[str]:
    """The exception class names a handler's type names (``None``: a bare ``except:``)."""
    if node is None:
        return ["<bare>"]
    if isinstance(node, ast.Tuple):
        return [n for elt in node.elts for n in _names(elt)]
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Attribute):  # builtins.Exception
        return [node.attr]
    return []  # a call or a variable: a specific class computed at run time


def _reraises(handler: ast.ExceptHandler) -> bool:
    last = handler.body[-1]
    return isinstance(last, ast.Raise) and last.exc is None


def broad_handlers(source: str, filename: str = "<source>") -> list[int]:
    """Line numbers of the broad handlers in ``source`` that swallow (do not end in a bare ``raise``)."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.ExceptHandler) and not _reraises(node):
            names = _names(node.type)
            if "<bare>" in names or BROAD & set(names):
                found.append(node.lineno)
    return found


def test_the_scan_finds_each_kind_of_broad_handler():
    src = """
try:
    pass
except Exception:
    x = 1
try:
    pass
except (ValueError, BaseException) as exc:
    x = 2
try:
    pass
except:
    x = 3
try:
    pass
except builtins.Exception:
    x = 4
try:
    pass
except BaseException:
    cleanup()
    raise
try:
    pass
except (ValueError, KeyError):
    x = 5
try:
    pass
except _errors():
    x = 6
"""
    assert broad_handlers(src) == [4, 8, 12, 16]


def test_library_has_no_broad_except_outside_the_boundaries():
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 50  # the package itself was scanned, not an empty folder
    offenders = []
    for path in files:
        rel = path.relative_to(PACKAGE).as_posix()
        if rel in BOUNDARIES:
            continue
        offenders += [f"{rel}:{line}" for line in broad_handlers(path.read_text(encoding="utf-8"), rel)]
    assert offenders == [], "catch the exceptions you mean (an AuxfabError, GEOSException, LinAlgError...)"


@pytest.mark.parametrize("rel", sorted(BOUNDARIES))
def test_each_boundary_exists(rel):
    # a renamed boundary module would silently widen nothing, but would leave a stale allowance here
    assert (PACKAGE / rel).is_file()
