"""The package's layers and its acyclic imports, as import-linter checks them (``.importlinter``).

The tree reads as the paper's pipeline: ``core`` values under ``io`` under the
``mechanism`` (the kinematic model) under ``design`` under ``fab``, and the application
(``inputs``, ``run_config``, ``run_files``, ``pipeline``, ``cli``, ``sweep``,
``server``, ``commands``) on top.  Imports under ``TYPE_CHECKING`` count.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _lint(src: Path, cwd: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` of the package under ``src`` with the project's contracts."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    exe = Path(sys.executable).with_name("lint-imports")
    return subprocess.run([str(exe), "--config", str(ROOT / ".importlinter"), "--no-cache"], cwd=cwd, env=env,
                          capture_output=True, text=True, encoding="utf-8", timeout=300)


def test_the_contracts_hold():
    out = _lint(ROOT / "src", ROOT)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "Contracts: 2 kept, 0 broken." in out.stdout


@pytest.mark.parametrize("module, line, broken", [
    # a core value reaching up into fabrication: a layer broken
    ("core/model.py", "from ..fab import parts  # noqa: F401\n", "auxfab.core.model -> auxfab.fab.parts"),
    # a cycle hidden behind TYPE_CHECKING (geometry and model named each other so until issue 27)
    ("core/geometry.py", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .model import Shape\n",
     "No cycles are allowed in auxfab.core"),
])
def test_an_upward_import_or_a_cycle_breaks_them(tmp_path, module, line, broken):
    src = tmp_path / "src"
    shutil.copytree(ROOT / "src" / "auxfab", src / "auxfab", ignore=shutil.ignore_patterns("__pycache__"),
                    symlinks=True)
    path = src / "auxfab" / module
    path.write_text(path.read_text(encoding="utf-8") + "\n" + line, encoding="utf-8")
    out = _lint(src, tmp_path)
    assert out.returncode != 0 and broken in out.stdout, out.stdout[-3000:]
