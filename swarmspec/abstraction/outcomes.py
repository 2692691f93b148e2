"""A per-user store of move outcomes: `check` does not simulate again what it simulated before.

The feasibility stage simulates each kind of move from its worst-case starts with the
controller's QP. `moves.MoveChecker` runs every simulation in the frame of the source cell
(that cell at (0, 0)), so an outcome is a function of its key alone (the kind of move, the
start, the boxes relative to the cell) plus what every key of a mission shares: the
controller parameters, the formations, the cell size, and the code and libraries that
decide it. That shared part is the store's fingerprint; each fingerprint has a folder under
`locations.home()/cache/feasibility/`. A stored outcome is the very value a new simulation
would give (floats round-trip through JSON exactly), so a mission checks to the same output
with or without the store; tests check that.

`SWARMSPEC_FEASIBILITY_STORE=off` in the environment turns it off. A file that cannot be
read or written is treated as empty: the store only saves time.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import sys
from functools import cache
from importlib import util
from pathlib import Path

from swarmspec import locations
from swarmspec.mission import Mission

FORMAT = 1
"""Bumped when the file layout or the meaning of a key changes."""
CODE = ("swarmspec.abstraction.feasibility", "swarmspec.abstraction.moves",
        "swarmspec.abstraction.dfts", "swarmspec.mission", "swarmspec.controller.runtime",
        "swarmspec.controller.qp", "swarmspec.controller.rows",
        "swarmspec.controller.program", "swarmspec.controller.params")
"""The modules whose code decides an answer (the simulation, the verdict over the starts,
the grouping, the map geometry): any change to them is a new fingerprint."""
LIBRARIES = ("numpy", "casadi", "scipy")
MAX_FILES = 256
"""Fingerprints kept; the least recently written go first."""
MAX_BYTES = 256 * 2**20
"""And at most this much on disk in all (a 16 x 16 map's answers take about 1 MB)."""
MAX_ENTRIES = 200_000
"""Answers kept per section of a fingerprint (about 20 MB); past that, new ones are not
saved."""
SWITCH = "SWARMSPEC_FEASIBILITY_STORE"

Key = tuple[object, ...]
Stored = list[object]
"""An answer as a JSON list (`moves` and `feasibility` say how theirs is laid out)."""


def enabled() -> bool:
    return os.environ.get(SWITCH, "on").lower() not in ("off", "0", "no", "false")


def folder() -> Path:
    return locations.home() / "cache" / "feasibility"


@cache
def code_digest() -> str:
    """The deciding code (`CODE`) and the libraries, as one hash."""
    digest = hashlib.sha256(f"{FORMAT} {sys.version_info[:3]}".encode())
    for name in CODE:
        spec = util.find_spec(name)
        if spec is None or spec.origin is None:
            return ""  # cannot tell which code runs: do not store
        digest.update(Path(spec.origin).read_bytes())
    for name in LIBRARIES:
        digest.update(f"{name} {_version(name)}".encode())
    return digest.hexdigest()


def _version(library: str) -> str:
    """The library's version file, hashed (the same whether or not the library is loaded
    yet; importlib.metadata would cost more than the rest of a warm check)."""
    spec = util.find_spec(library)
    if spec is None or spec.origin is None:
        return "-"
    package = Path(spec.origin).parent
    for name in ("version.py", "__init__.py"):
        if (package / name).is_file():
            return hashlib.sha256((package / name).read_bytes()).hexdigest()
    return "-"


def fingerprint(mission: Mission) -> str:
    """What every outcome of `mission` depends on besides its key."""
    shared = {
        "code": code_digest(),
        "params": dataclasses.asdict(mission.params),
        "formations": sorted((f.name, [list(map(float, p)) for p in f.offsets])
                             for f in mission.formations),
        "cell_size": mission.grid.cell_size,
    }
    return hashlib.sha256(json.dumps(shared, sort_keys=True).encode()).hexdigest()


class OutcomeStore:
    """The stored answers of one fingerprint, in sections ("outcome": one simulation;
    "failure", "group": one move's verdict over its starts; "assignment": whether a
    switch re-assigns robots), each a JSON file in the fingerprint's folder, read when
    first asked and written back by `save`."""

    def __init__(self, where: Path | None) -> None:
        self.where = where
        self._stored: dict[str, dict[str, Stored]] = {}
        self._new: dict[str, dict[str, Stored]] = {}
        self.hits = 0

    @classmethod
    def for_mission(cls, mission: Mission) -> OutcomeStore:
        """The mission's store, or one that keeps nothing when the store is off."""
        if not enabled() or not code_digest():
            return cls(None)
        return cls(folder() / fingerprint(mission)[:40])

    def get(self, section: str, key: Key) -> Stored | None:
        if self.where is None:
            return None
        if section not in self._stored:
            self._stored[section] = _read(self.where / f"{section}.json")
        found = self._stored[section].get(_text(key))
        if found is not None:
            self.hits += 1
        return found

    def put(self, section: str, key: Key, value: Stored) -> None:
        if self.where is None:
            return
        new = self._new.setdefault(section, {})
        if len(new) + len(self._stored.get(section, ())) < MAX_ENTRIES:
            new[_text(key)] = value

    def save(self) -> None:
        """Write the new answers (merged with what another process wrote meanwhile)."""
        if self.where is None or not any(self._new.values()):
            return
        try:
            self.where.mkdir(parents=True, exist_ok=True)
            for section, new in sorted(self._new.items()):
                if new:
                    self._stored[section] = _write(self.where / f"{section}.json", new)
            self._new = {}
            os.utime(self.where)
            _trim(self.where.parent)
        except OSError:
            return  # a read-only or full disk costs time, not correctness


def _text(key: Key) -> str:
    # keys hold only str, int, float, bool, None and tuples of them: repr is exact and
    # stable for a given Python version (which is part of the fingerprint)
    return repr(key)


def _read(path: Path) -> dict[str, Stored]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        return {}
    answers = data.get("answers")
    return answers if isinstance(answers, dict) else {}


def _write(path: Path, new: dict[str, Stored]) -> dict[str, Stored]:
    """Add `new` to the file at `path` (atomically); what it holds afterwards."""
    merged = {**_read(path), **new}
    partial = path.with_name(f".{path.name}.{os.getpid()}")
    partial.write_text(json.dumps({"format": FORMAT, "answers": merged}, sort_keys=True),
                       encoding="utf-8")
    os.replace(partial, path)
    return merged


def _trim(where: Path) -> None:
    """Keep the most recently written fingerprints, at most MAX_FILES and MAX_BYTES."""
    sized = []
    for kept in where.iterdir():
        if kept.is_dir():
            size = sum(p.stat().st_size for p in kept.iterdir())
            sized.append((kept.stat().st_mtime_ns, kept.name, kept, size))
    sized.sort(reverse=True)  # newest first
    total = 0
    for count, (_, _, kept, size) in enumerate(sized):
        total += size
        if count >= MAX_FILES or (count > 0 and total > MAX_BYTES):
            shutil.rmtree(kept, ignore_errors=True)
