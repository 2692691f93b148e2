"""The wheel carries the grammar and the templates, and works when not installed editable."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # builds and installs a wheel

ROOT = Path(__file__).resolve().parent.parent


def source_copy(tmp_path: Path) -> Path:
    """What the wheel is built from, copied: setuptools writes build/ next to its input, and
    nothing a test runs may write into the source tree."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for folder in ("swarmspec", "grammars"):
        shutil.copytree(ROOT / folder, src / folder,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return src


def test_wheel_ships_grammar_and_templates_and_runs(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(tmp_path / "wheel"), str(source_copy(tmp_path))],
                   check=True, capture_output=True)
    wheel = next((tmp_path / "wheel").glob("swarmspec-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"swarmspec/grammars/swarm.lark", "swarmspec/codegen/templates/controller.py.j2",
            *(f"swarmspec/controller/{name}.py" for name in ("params", "qp", "program",
                                                              "runtime"))} <= names
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(target), str(wheel)], check=True, capture_output=True)
    spec = str(ROOT / "specs" / "paper_case.swarm")
    script = ("import swarmspec.frontend.parser as p, sys; "
              f"assert p.__file__.startswith({str(target)!r}), p.__file__; "
              f"from swarmspec.cli import main; sys.exit(main(['lint', {spec!r}]))")
    env = {"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "ok (0 errors" in proc.stdout
