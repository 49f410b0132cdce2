"""The README is a front page (issue 27): short, the two set-up commands first, every document linked.

The reference lives in ``docs/*.md`` and ``CONTRIBUTING.md``; these tests keep the pages reachable from
the README and every relative link and picture of them pointing at a file (and a heading) that exists.
The commands in their shell blocks are run by ``tests/test_readme_commands.py``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]
MAX_README_LINES = 300
SETUP = [
    "python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/auxfab run",
    'python3 -m venv .venv && .venv/bin/pip install -e ".[test]" && .venv/bin/python -m pytest -n auto',
]

_FENCE = re.compile(r"^\s*```")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def _unfenced(text: str) -> str:
    """``text`` with the lines of its fenced blocks blanked."""
    lines, inside = [], False
    for line in text.splitlines():
        if _FENCE.match(line):
            inside = not inside
            lines.append("")
            continue
        lines.append("" if inside else line)
    return "\n".join(lines)


def _prose(text: str) -> str:
    """``text`` without its fenced blocks and inline code spans (links there are not links)."""
    return re.sub(r"(`+)(?:(?!\1).)+?\1", "", _unfenced(text))


def slug(heading: str) -> str:
    """GitHub's anchor of a heading.

    >>> slug("Internal errors and `--debug`")
    'internal-errors-and---debug'
    >>> slug("Frames, rotations and inputs")
    'frames-rotations-and-inputs'
    """
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """The anchors of ``path``'s headings (a repeated heading gets ``-1``, ``-2``, ... as on GitHub)."""
    seen: dict[str, int] = {}
    out = set()
    for line in _unfenced(path.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        base = slug(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(path: Path) -> list[str]:
    """The link and picture targets of ``path``'s prose."""
    return _LINK.findall(_prose(path.read_text(encoding="utf-8")))


def test_the_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines; move reference material to docs/"


def test_the_readme_starts_with_the_two_setup_commands():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("# ") and lines[1] == ""
    assert lines[2:6] == ["```sh", *SETUP, "```"], lines[:8]
    assert SETUP[1] in (ROOT / ".ci" / "run").read_text(encoding="utf-8")  # CI runs the test command verbatim


def test_every_document_is_linked_from_the_readme():
    targets = {(README.parent / t.split("#")[0]).resolve() for t in links(README) if not _SCHEME.match(t)}
    missing = [p.relative_to(ROOT).as_posix() for p in PAGES[1:] if p.resolve() not in targets]
    assert not missing, f"not linked from README.md: {missing}"


def test_the_readme_shows_one_picture_of_docs():
    pictures = re.findall(r"!\[[^\]]*\]\(([^)\s]+)", _prose(README.read_text(encoding="utf-8")))
    assert len(pictures) == 1 and pictures[0].startswith("docs/") and (ROOT / pictures[0]).is_file()


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_and_picture_exists(page):
    broken = []
    for target in links(page):
        if _SCHEME.match(target):
            continue
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page.resolve()
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading with that anchor in {dest.relative_to(ROOT).as_posix()}")
    assert not broken, f"{page.relative_to(ROOT).as_posix()}: {broken}"


def test_every_picture_of_docs_is_shown_somewhere():
    shown = {(page.parent / t).resolve() for page in PAGES for t in links(page) if t.endswith(".png")}
    unshown = [p.name for p in sorted((ROOT / "docs").glob("*.png")) if p.resolve() not in shown]
    assert not unshown, f"docs pictures no page shows: {unshown}"
