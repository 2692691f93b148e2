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

The code in the fingerprint is not a hand-written list: it is every swarmspec module that
the modules writing answers (`DECIDING`) import, transitively, read off their source with
`ast` (`deciding_modules`): `import` and `from` statements anywhere in a file (inside
functions and `if TYPE_CHECKING:` blocks too), relative ones resolved, plus the packages
Python runs on the way (`swarmspec/__init__.py`, ...). A module added to that graph, such
as `geometry.py` under `dfts.py`, is covered without anyone remembering to list it;
`tests/test_outcomes.py` checks the graph against grimp's (the import graph import-linter
uses). The modules are hashed in sorted order of their names (never their paths), so the
fingerprint is the same in every process and working directory. Parsing them costs about
60 ms, so each one's imports are kept in `folder()/imports.json` (`SCANS`) under the hash
of its bytes and used only while that matches (a warm digest takes about 3 ms).

Every file is written atomically (`swarmspec.files`). Trimming (`_trim`, past
`MAX_STORE_FINGERPRINTS` or `MAX_STORE_BYTES`) deletes only the folders the store made: a
40-hex-digit name holding the `MARKER` file the store writes in each, file by file, never
through a symbolic link, and never a folder holding anything the store does not write; it
also removes temporaries left by a killed process. The folder may be a link to a folder of
the user's: nothing else in it is touched. (A folder written before the marker existed gets
it when it is written again.)

`SWARMSPEC_FEASIBILITY_STORE=off` in the environment turns it off. A file that cannot be
read or written is treated as empty: the store only saves time.

Nothing read back is trusted as it is: a section file is two lines, a header holding the
SHA-256 of the second, the answers, and is used only while that hash matches (verdicts
swapped in an editor, or a file cut short, were trusted before). Each file is read only if
it is a regular file (`files.open_regular`: a FIFO hung `check`) of at most
MAX_STORE_SECTION_BYTES (/dev/zero filled the memory), and its nesting is checked without
recursion before it is parsed (200,000 levels crashed every later `check` with a
RecursionError). A damaged section is treated as absent, with a warning on standard error,
and replaced by the next save.
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import hashlib
import json
import os
import re
import stat
import sys
import time
from functools import cache
from importlib import util
from pathlib import Path

from swarmspec import files, locations
from swarmspec.limits import (
    MAX_JSON_DEPTH,
    MAX_STORE_BYTES,
    MAX_STORE_ENTRIES,
    MAX_STORE_FINGERPRINTS,
    MAX_STORE_SECTION_BYTES,
)
from swarmspec.mission import Mission

FORMAT = 2
"""Bumped when the file layout or the meaning of a key changes (2: a section is a header
line with the hash of its answers, then the answers)."""
DECIDING = ("swarmspec.abstraction.feasibility", "swarmspec.abstraction.moves")
"""The modules that produce the stored answers (`moves` the outcomes, `feasibility` the
verdicts, groups and assignments): they, and every swarmspec module they import
(`deciding_modules`), decide an answer, and any change to their bytes is a new fingerprint."""
PACKAGE = "swarmspec"
SCANS = "imports.json"
"""The file, in `folder()`, keeping each deciding module's imports by the hash of its bytes:
parsing them all costs about 60 ms, reading them back about 2 ms."""
ROOT = Path(__file__).resolve().parent.parent
"""The folder of the `swarmspec` package (this file's grandparent, whatever the working
directory)."""
LIBRARIES = ("numpy", "casadi", "scipy")
SWITCH = "SWARMSPEC_FEASIBILITY_STORE"
ENTRY = re.compile(r"[0-9a-f]{40}\Z")
"""The name of a fingerprint's folder (`OutcomeStore.for_mission`)."""
MARKER = ".swarmspec-feasibility-store"
"""Written in every fingerprint's folder: `_trim` deletes no folder without it."""
MARKER_TEXT = ("This folder is a fingerprint of swarmspec's feasibility store "
               "(swarmspec/abstraction/outcomes.py); swarmspec deletes it when the store is "
               "trimmed.\n")
SECTION_FILE = re.compile(r"[a-z_]+\.json\Z")
"""The files of a fingerprint's folder, one per section."""
LEGACY_TEMPORARY = re.compile(r"\.[a-z_]+\.json\.[0-9]+\Z")
"""`.SECTION.json.PID`: a temporary written by swarmspec before `swarmspec.files`."""
STALE_SECONDS = 600.0
"""A temporary this old was left by a process that died: trimming removes it."""

Key = tuple[object, ...]
Stored = list[object]
"""An answer as a JSON list (`moves` and `feasibility` say how theirs is laid out)."""


def enabled() -> bool:
    return os.environ.get(SWITCH, "on").lower() not in ("off", "0", "no", "false")


def folder() -> Path:
    return locations.home() / "cache" / "feasibility"


@cache
def code_digest() -> str:
    """The deciding code (`deciding_modules`) and the libraries, as one hash; "" (do not
    store) when the code cannot be read."""
    try:
        sources = _sources()
    except (OSError, SyntaxError, ValueError):
        return ""  # cannot tell which code runs
    digest = hashlib.sha256(f"{FORMAT} {sys.version_info[:3]}".encode())
    for name, data in sorted(sources.items()):
        digest.update(f"\n{name} {len(data)}\n".encode())
        digest.update(data)
    for name in LIBRARIES:
        digest.update(f"{name} {_version(name)}".encode())
    return digest.hexdigest()


def deciding_modules() -> tuple[str, ...]:
    """Every swarmspec module that `DECIDING` imports, transitively, and they: sorted."""
    return tuple(sorted(_sources()))


def direct_imports(name: str) -> set[str]:
    """The swarmspec modules that the module `name` imports itself (not the packages above
    them, which `_sources` adds)."""
    _file.cache_clear()
    path = _file(name)
    if path is None:
        raise OSError(f"no source for {name}")
    return {_module(named) for named in _named(name, path, path.read_bytes())}


def _sources() -> dict[str, bytes]:
    """The bytes of `DECIDING` and of every module they import (at module level or in a
    function), by module name, and of the packages above each."""
    _file.cache_clear()
    where = folder() / SCANS
    scanner = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()
    scans = _read_scans(where, scanner)
    found: dict[str, bytes] = {}
    rescanned = False
    waiting = list(DECIDING)
    while waiting:
        name = waiting.pop()
        if name in found:
            continue
        path = _file(name)
        if path is None:
            raise OSError(f"no source for {name}")
        found[name] = data = path.read_bytes()
        stamp = hashlib.sha256(path.name.encode() + b"\0" + data).hexdigest()
        scan = scans.get(name)
        if scan is None or scan[0] != stamp:
            scan = scans[name] = (stamp, sorted(_named(name, path, data)))
            rescanned = True
        waiting.extend(_module(named) for named in scan[1])
        waiting.extend(_parents(name))
    if rescanned and enabled():
        _write_scans(where, scanner, {name: scans[name] for name in sorted(found)})
    return found


def _parents(name: str) -> list[str]:
    """The packages Python runs before the module `name`."""
    parts = name.split(".")
    return [".".join(parts[:end]) for end in range(1, len(parts))]


@cache
def _file(name: str) -> Path | None:
    """The source of the swarmspec module `name`, if there is one (remembered while
    `_sources` runs)."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    where = ROOT.joinpath(*parts[1:])
    if (where / "__init__.py").is_file():
        return where / "__init__.py"
    module = where.parent / f"{where.name}.py"
    return module if len(parts) > 1 and module.is_file() else None


def _module(named: str) -> str:
    """The module an import of `named` counts as, as grimp counts it: `named` if it is a
    module, else the nearest one above (`from a import b` imports the module `a.b` if there
    is one, else `a`)."""
    while _file(named) is None and "." in named:
        named = named.rpartition(".")[0]
    return named


def _named(name: str, path: Path, data: bytes) -> set[str]:
    """The swarmspec names that the module `name` (at `path`, holding `data`) imports
    anywhere in its code (`import a.b` names `a.b`, `from a import b` names `a.b`), relative
    imports made absolute; `_module` says which module each one is."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    named: set[str] = set()
    for node in ast.walk(ast.parse(data, str(path))):
        if isinstance(node, ast.Import):
            named.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = [node.module] if node.module else []
            if node.level:  # from .. import x: the package, less level - 1 names
                base = package[:len(package) - node.level + 1] + base
            named.update(".".join([*base, alias.name]) for alias in node.names)
    return {n for n in named if _ours(n)}


def _ours(name: str) -> bool:
    return name == PACKAGE or name.startswith(PACKAGE + ".")


Scan = tuple[str, list[str]]
"""A module's stamp (the hash of its file name and bytes) and the names it imports."""


def _read_scans(where: Path, scanner: str) -> dict[str, Scan]:
    """The scans saved by an earlier process, if this very scanner (outcomes.py, by its
    hash) made them; each is used only while its module's bytes still match its stamp."""
    try:
        data = _json(files.read_bounded(where, MAX_STORE_SECTION_BYTES))
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("format") != FORMAT \
            or data.get("scanner") != scanner or not isinstance(data.get("modules"), dict):
        return {}
    scans: dict[str, Scan] = {}
    for name, scan in data["modules"].items():
        if isinstance(scan, list) and len(scan) == 2 and isinstance(scan[0], str) \
                and isinstance(scan[1], list) \
                and all(isinstance(n, str) and _ours(n) for n in scan[1]):
            scans[name] = (scan[0], scan[1])
    return scans


def _write_scans(where: Path, scanner: str, scans: dict[str, Scan]) -> None:
    try:
        where.parent.mkdir(parents=True, exist_ok=True)
        files.write_text(where, json.dumps({"format": FORMAT, "scanner": scanner,
                                            "modules": scans}, sort_keys=True))
    except OSError:
        return  # the next process scans again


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
        if len(new) + len(self._stored.get(section, ())) < MAX_STORE_ENTRIES:
            new[_text(key)] = value

    def save(self) -> None:
        """Write the new answers (merged with what another process wrote meanwhile)."""
        if self.where is None or not any(self._new.values()):
            return
        try:
            self.where.mkdir(parents=True, exist_ok=True)
            _mark(self.where)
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


def _json(data: bytes) -> object:
    """Parsed JSON, at most MAX_JSON_DEPTH deep (checked first, without recursion); a
    ValueError otherwise."""
    if files.too_deep(data, MAX_JSON_DEPTH):
        raise ValueError(f"lists and objects nested more than {MAX_JSON_DEPTH} deep")
    return json.loads(data)


def _read(path: Path) -> dict[str, Stored]:
    """The answers of the section file at `path`; {} when there is none, when another
    version of the store wrote it, and, with a warning, when it is damaged."""
    try:
        return _answers(files.read_bounded(path, MAX_STORE_SECTION_BYTES))
    except FileNotFoundError:
        return {}
    except OSError as exc:
        _warn(path, f"cannot read it: {exc.strerror or exc}")
    except ValueError as exc:
        _warn(path, str(exc))
    return {}


def _answers(data: bytes) -> dict[str, Stored]:
    """The answers of a section file's bytes ({} for another format); a ValueError saying
    what is wrong with them."""
    head, newline, body = data.partition(b"\n")
    try:
        header = _json(head)
    except ValueError as exc:
        raise ValueError(f"not a section of the store ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        return {}  # an older layout is no damage: its fingerprint is simply not used any more
    if not newline or header.get("sha256") != hashlib.sha256(body).hexdigest():
        raise ValueError("its answers do not match the hash it records (edited, or cut short)")
    answers = _json(body)
    if not isinstance(answers, dict) or not all(isinstance(v, list) for v in answers.values()):
        raise ValueError("its answers are not a JSON object of lists")
    return answers


_warned: set[Path] = set()


def _warn(path: Path, problem: str) -> None:
    """Say once per process that the section file at `path` is ignored, and why."""
    if path not in _warned:
        _warned.add(path)
        print(f"{path}: warning: {problem}; the feasibility store ignores it (it only saves "
              "time: those moves are simulated again, and the next save replaces the file)",
              file=sys.stderr)


def _write(path: Path, new: dict[str, Stored]) -> dict[str, Stored]:
    """Add `new` to the file at `path` (atomically); what it holds afterwards."""
    merged = {**_read(path), **new}
    body = json.dumps(merged, sort_keys=True).encode("utf-8") + b"\n"
    header = json.dumps({"format": FORMAT, "sha256": hashlib.sha256(body).hexdigest()},
                        sort_keys=True).encode("utf-8")
    files.write_bytes(path, header + b"\n" + body)
    return merged


def _mark(entry: Path) -> None:
    """Write the marker that tells `_trim` this folder is the store's own."""
    marker = entry / MARKER
    if not marker.is_file():
        files.write_text(marker, MARKER_TEXT)


def _owned(entry: os.DirEntry[str]) -> bool:
    """Whether `entry` of the store's folder is a fingerprint's folder this store made: a
    real folder (not a symbolic link) with an `ENTRY` name holding the `MARKER` file."""
    if not ENTRY.match(entry.name) or not entry.is_dir(follow_symlinks=False):
        return False
    try:
        return stat.S_ISREG(os.lstat(os.path.join(entry.path, MARKER)).st_mode)
    except OSError:
        return False


def _temporary(name: str) -> bool:
    """A temporary file of the store's writes (`swarmspec.files`, or `.NAME.PID` as written
    before it)."""
    return files.is_temporary(name) or LEGACY_TEMPORARY.match(name) is not None


def _contents(entry: Path) -> tuple[int, list[Path], bool]:
    """The bytes the store's files in `entry` take, those files (the marker last), and
    whether anything else is there (then the folder is never deleted). Temporaries older
    than `STALE_SECONDS` are removed on the way: their process died before renaming them."""
    size, mine, foreign, marker = 0, [], False, None
    now = time.time()
    with os.scandir(entry) as found:
        for item in found:
            st = item.stat(follow_symlinks=False)
            if not stat.S_ISREG(st.st_mode):
                foreign = True  # a folder or a link: not something the store writes
            elif _temporary(item.name):
                if _removed_if_stale(item.path, st, now):
                    continue
                mine.append(Path(item.path))
            elif item.name == MARKER:
                marker = Path(item.path)
                continue
            elif SECTION_FILE.match(item.name):
                mine.append(Path(item.path))
            else:
                foreign = True
            size += st.st_size
    return size, [*mine, *([marker] if marker else [])], foreign


def _removed_if_stale(path: str, st: os.stat_result, now: float) -> bool:
    """Remove the temporary at `path` if it is older than `STALE_SECONDS` (its process died
    before renaming it); whether it was."""
    if now - st.st_mtime <= STALE_SECONDS:
        return False
    with contextlib.suppress(OSError):
        os.unlink(path)
    return True


def _remove_stale_scans(where: Path) -> None:
    """Temporaries of `SCANS` in the store's own folder whose process died."""
    now = time.time()
    with os.scandir(where) as found:
        for item in found:
            if item.name.startswith(f".{SCANS}.") and _temporary(item.name) \
                    and item.is_file(follow_symlinks=False):
                _removed_if_stale(item.path, item.stat(follow_symlinks=False), now)


def _delete(entry: Path, mine: list[Path]) -> None:
    """Remove the store's files in `entry` (the marker last) and then the folder; a file
    that appeared meanwhile keeps the folder (rmdir fails on a folder that is not empty)."""
    for path in mine:
        with contextlib.suppress(OSError):
            os.unlink(path)
    with contextlib.suppress(OSError):
        os.rmdir(entry)


def _trim(where: Path) -> None:
    """Keep the most recently written fingerprints, at most MAX_STORE_FINGERPRINTS and
    MAX_STORE_BYTES.

    Only the store's own folders count and are deleted (`_owned`: the name and the marker),
    file by file, never through a symbolic link, and only while they hold nothing but the
    store's files: whatever else lives in `where` (it may be a link to a folder of the
    user's) is never touched."""
    _remove_stale_scans(where)
    sized = []
    with os.scandir(where) as found:
        for entry in found:
            if _owned(entry):
                st = entry.stat(follow_symlinks=False)
                size, mine, foreign = _contents(Path(entry.path))
                with contextlib.suppress(OSError):  # a temporary removed is no new answer
                    os.utime(entry.path, ns=(st.st_atime_ns, st.st_mtime_ns),
                             follow_symlinks=False)
                sized.append((st.st_mtime_ns, entry.name, Path(entry.path), size, mine,
                              foreign))
    sized.sort(reverse=True)  # newest first
    total = 0
    for count, (_, _, kept, size, mine, foreign) in enumerate(sized):
        total += size
        full = count >= MAX_STORE_FINGERPRINTS or (count > 0 and total > MAX_STORE_BYTES)
        if full and not foreign:
            _delete(kept, mine)
