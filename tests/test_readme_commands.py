"""Every ``auxfab`` command in the shell blocks of the README, docs/*.md and CONTRIBUTING.md runs as written (issue 26).

The commands run in order, in a scratch copy of the repository (so that ``outputs/`` and the files one
command writes for the next are where the README says), through this interpreter's ``python -m auxfab``.
``auxfab serve`` is started, its page and API probed over loopback, and stopped; ``--open`` goes to a
browser command that does nothing (``BROWSER=true``).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted(ROOT.glob("CONTRIBUTING.md"))]
_FENCE = re.compile(r"^```(\w*)\s*$")


def shell_commands(text: str) -> list[str]:
    """The ``auxfab`` commands of a Markdown text's fenced blocks, in order.

    A line ``A && B && .venv/bin/auxfab run`` (the set-up line) gives its last step;
    the set-up's install steps and the test command are CI's (``.ci/run``), not this test's.

    >>> shell_commands("x\\n```sh\\nauxfab metric example:   # a comment\\nls\\n```\\nauxfab no")
    ['auxfab metric example:   # a comment']
    """
    out, inside = [], False
    for line in text.splitlines():
        if _FENCE.match(line.strip()):
            inside = not inside
            continue
        if not inside:
            continue
        step = line.strip().split("&&")[-1].strip()
        if step.startswith(".venv/bin/auxfab "):
            step = step[len(".venv/bin/"):]
        if step == ".venv/bin/auxfab":
            step = "auxfab"
        if step == "auxfab" or step.startswith("auxfab "):
            out.append(step)
    return out


def commands() -> list[tuple[str, str]]:
    return [(doc.relative_to(ROOT).as_posix(), c) for doc in DOCUMENTS
            for c in shell_commands(doc.read_text(encoding="utf-8"))]


def test_the_documents_hold_the_commands_a_user_reads():
    found = [c for _, c in commands()]
    # the first set-up command, a run and the editor at least: an empty list would pass vacuously
    assert "auxfab run" in found
    assert any(c.startswith("auxfab serve") for c in found)
    assert len(found) >= 8


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    dest = tmp_path_factory.mktemp("repo") / "auxfab"
    shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(".git", ".venv*", "outputs", "__pycache__",
                                                            "*.egg-info", ".pytest_cache", ".hypothesis"))
    (dest / "outputs").mkdir()
    return dest


def _env() -> dict[str, str]:
    env = dict(os.environ, BROWSER="true", PYTHONUNBUFFERED="1", PYTHONUTF8="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _serve(argv: list[str], cwd: Path) -> None:
    """Start ``auxfab serve ...``, read its URL, fetch the page and the example, stop it with Ctrl-C."""
    if "--port" not in argv:
        argv = [*argv, "--port", "0"]  # the README's 8765 may be taken on a CI machine; the command is the same
    proc = subprocess.Popen([sys.executable, "-m", "auxfab", *argv], cwd=cwd, env=_env(), text=True, encoding="utf-8",
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        url, seen = None, []
        while url is None and len(seen) < 50:  # the URL line, after whatever the server logs first
            seen.append(proc.stdout.readline())
            url = re.search(r"http://[\w.\[\]:]+/", seen[-1])
        assert url, seen
        with urllib.request.urlopen(url.group(0), timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
        with urllib.request.urlopen(url.group(0) + "api/example", timeout=60) as example:
            assert example.status == 200 and b"tessellation" in example.read()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    assert proc.returncode in (0, 130, -signal.SIGINT), proc.returncode


@pytest.mark.slow
def test_every_documented_command_runs_in_order(scratch):
    for doc, command in commands():
        argv = shlex.split(command, comments=True)[1:]
        if argv and argv[0] == "serve":
            _serve(argv, scratch)
            continue
        proc = subprocess.run([sys.executable, "-m", "auxfab", *argv], cwd=scratch, env=_env(), text=True,
                              encoding="utf-8", capture_output=True, timeout=900)
        assert proc.returncode == 0, f"{doc}: {command}\n{proc.stderr[-2000:]}"
        assert "Traceback" not in proc.stderr
