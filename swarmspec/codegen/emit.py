"""The pipeline behind `swarmspec compile`: lint -> synthesize -> emit.

Writes nothing unless the mission is valid and realizable; the output is
byte-identical for the same mission and module name, wherever it is written.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import keyword
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from swarmspec import files
from swarmspec.codegen import render as codegen
from swarmspec.locations import build_dir
from swarmspec.mission import Mission
from swarmspec.synthesis.strategy import Strategy

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class ModuleNameError(ValueError):
    """The requested module name cannot be imported as a Python module."""


@functools.cache
def imported_modules() -> frozenset[str]:
    """The top-level modules a generated controller imports (its embedded code's imports)."""
    names = set(codegen.THIRD_PARTY)
    for path in codegen.EMBEDDED:
        for node in codegen.embedded_source(path).imports:
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif node.module:
                names.add(node.module.split(".")[0])
    return frozenset(names)


def module_name_problem(name: str) -> str | None:
    """Why `import NAME` would fail, or import something else than the controller; None if
    `name` is a good module name."""
    if not IDENTIFIER.match(name):
        return (f"'{name}' is not a valid Python module name: use letters, digits and '_', "
                "not starting with a digit")
    if keyword.iskeyword(name) or keyword.issoftkeyword(name):
        return f"'{name}' is a Python keyword, so 'import {name}' would fail"
    if name.startswith("__") and name.endswith("__"):
        return (f"'{name}' is a special name: Python gives names like __init__ and __main__ to "
                "packages and scripts")
    if name in imported_modules():
        return (f"'{name}' is a module the controller itself imports: the file would shadow "
                "it, and 'import' would find the wrong one")
    if name == "swarmspec":
        return "'swarmspec' is the compiler's own package: the file would shadow it"
    if name in sys.stdlib_module_names:
        return (f"'{name}' is a module of Python's standard library: the file would shadow it "
                "for every program run next to it")
    return None


def safe_module_name(name: str) -> str:
    """A good module name made from `name` (`numpy` -> `numpy_mission`)."""
    stem = name.strip("_") or "mission"
    for candidate in (name if module_name_problem(name) is None else "", f"{stem}_mission",
                      f"mission_{stem}"):
        if candidate and module_name_problem(candidate) is None:
            return candidate
    return "mission"


def check_module_name(name: str) -> str:
    """`name` if it is a good module name, else ModuleNameError saying why, with a hint."""
    problem = module_name_problem(name)
    if problem is not None:
        raise ModuleNameError(f"{problem}; choose another name with --name (e.g. --name "
                              f"{safe_module_name(name)})")
    return name


def default_module_name(name: str) -> str:
    """The module name for a mission named `name`: itself, or a safe one if importing it would
    fail or shadow another module (`class` -> `class_mission`, `numpy` -> `numpy_mission`)."""
    return safe_module_name(name)


def default_output(module_name: str, fmt: str) -> Path:
    """Where `compile` writes without `-o`: the user's build folder (`locations.py`)."""
    return build_dir() / f"{module_name}.{'json' if fmt == 'json' else 'py'}"


@dataclass(frozen=True)
class Artifact:
    path: Path
    text: str
    module_name: str


def render_text(mission: Mission, strategy: Strategy, *, module_name: str, fmt: str,
                source_file: str) -> str:
    """The controller module's text (or the JSON artifact's)."""
    if fmt == "json":
        return codegen.render_json(mission, strategy, source_file=source_file)
    return codegen.render_module(mission, strategy, module_name=module_name,
                                 source_file=source_file)


def emit(mission: Mission, strategy: Strategy, *, module_name: str, fmt: str,
         source_file: str, out: Path) -> Artifact:
    """Render the controller and write it to `out` (parent folders created), atomically:
    `out` is never read, and a failed write leaves the previous file whole
    (`swarmspec.files`)."""
    text = render_text(mission, strategy, module_name=module_name, fmt=fmt,
                       source_file=source_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    files.write_text(out, text)
    return Artifact(out, text, module_name)


@functools.cache
def toolchain_fingerprint() -> str:
    """Hash of swarmspec's own code: a cached module is stale when any of it changes."""
    package = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for path in sorted([*package.rglob("*.py"), *package.rglob("*.j2")]):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def cached_module(mission: Mission, strategy: Strategy, cache: Path) -> Path:
    """The compiled module for this source text and this swarmspec, reused when built.

    The cache is content-addressed: beside `NAME.py` is `NAME.sha256`, the hash of the
    module's bytes, written after it. The module is reused only when its bytes hash to that
    (a file cut short by a full disk or a kill, or edited, does not), and built again
    otherwise."""
    key = hashlib.sha256((mission.source_sha256 + toolchain_fingerprint()).encode()).hexdigest()
    name = f"{mission.name}_{key[:16]}"
    path = cache / f"{name}.py"
    stamp = cache / f"{name}.sha256"
    if not intact(path, stamp):
        artifact = emit(mission, strategy, module_name=name, fmt="python",
                        source_file=mission.file, out=path)
        files.write_text(stamp, hashlib.sha256(artifact.text.encode("utf-8")).hexdigest()
                         + "\n")
    return path


def intact(path: Path, stamp: Path) -> bool:
    """Whether the regular file `path` holds the bytes whose hash the file `stamp` records."""
    try:
        if not (path.is_file() and stamp.is_file()) or stamp.stat().st_size > 100:
            return False
        recorded = stamp.read_text(encoding="ascii").strip()
        return hashlib.sha256(path.read_bytes()).hexdigest() == recorded
    except (OSError, UnicodeDecodeError):
        return False
