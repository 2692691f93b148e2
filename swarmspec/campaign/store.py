"""The campaign's record: `runs.jsonl`, one JSON line per finished run, written as runs finish.

Line 1 is the header: what the campaign is (missions with their source and compiled
module hashes, runs, seed, duration, dt, perturbation grid). Every later line is one run
(`worker.run_one`). `--resume` reopens the file, checks the header describes the same
campaign (more or fewer runs, other grid points are allowed: `RESUMABLE`), checks every
complete line (`line_problem`: the first bad one is named, file:line) and drops a last line
cut off by a kill; the runs whose lines are there are not run again. The file is streamed,
a line at a time and at most MAX_RECORD_LINE_BYTES each, and only a regular file is read
(a FIFO or /dev/zero in its place is refused).

The file is only ever appended to, one synced line at a time; the header is written whole
(`swarmspec.files`), and a cut-off last line is dropped by writing the complete lines to a
new file that replaces the record, never by truncating it in place.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

from swarmspec import __version__, files
from swarmspec.campaign.perturb import label
from swarmspec.campaign.spec import RunSpec, Target
from swarmspec.limits import MAX_JSON_DEPTH, MAX_RECORD_LINE_BYTES

FILE = "runs.jsonl"
FORMAT = 1

Key = tuple[str, str, int]


class StoreError(Exception):
    """The run directory cannot hold or continue this campaign (the message says why)."""


def header(targets: Sequence[Target], *, runs: int, seed: int, duration: float, dt: float,
           grid: Mapping[str, Sequence[float]],
           plant: Mapping[str, object] | None = None) -> dict[str, Any]:
    """The record's first line; `plant` only when it is not the ideal one, so a record of
    the ideal plant reads (and resumes) as one written before plants existed."""
    return {
        "swarmspec_campaign": FORMAT, "swarmspec": __version__,
        "missions": [{"name": t.mission.name, "file": t.file,
                      "source_sha256": t.mission.source_sha256,
                      "module_sha256": t.module_sha256} for t in targets],
        "runs": runs, "seed": seed, "duration_s": duration, "dt_s": dt,
        "grid": {k: list(v) for k, v in grid.items()},
        **({} if plant is None else {"plant": dict(plant)}),
    }


def line_key(line: Mapping[str, Any]) -> Key:
    return (str(line["file"]), str(line["point"]), int(line["run"]))


def spec_key(targets: Sequence[Target], spec: RunSpec) -> Key:
    return (targets[spec.mission].file, label(spec.levels), spec.index)


RESUMABLE = ("runs", "grid")
"""Header fields `--resume` may change: a run's seed depends only on the campaign seed and
its index, and a point's runs only on its levels, so more runs or other points add runs to
the same campaign (the header is rewritten to say what was asked last)."""
IGNORED = ("swarmspec",)
"""Header fields that may differ on resume without a word: the version that wrote it."""

INTEGER, NUMBER, TEXT, OBJECT, LIST = "an integer", "a number", "a string", "an object", "a list"
LINE_FIELDS = {"file": TEXT, "mission": TEXT, "point": TEXT, "run": INTEGER, "seed": INTEGER,
               "verdict": TEXT, "perturbation": OBJECT, "duration_s": NUMBER, "dt_s": NUMBER}
"""What every run line holds (`worker.run_one`), as the summary reads it."""
OPTIONAL_FIELDS = {"failures": OBJECT, "qp_failures": INTEGER, "min_separation": NUMBER,
                   "min_clearance": NUMBER, "settle_margin_s": NUMBER,
                   "certified_share": NUMBER}
"""What the summary reads when a line has it (null allowed, except for the objects)."""
VERDICTS = ("pass", "fail", "error")


def _differences(old: Mapping[str, Any], new: Mapping[str, Any], *,
                 skip: Sequence[str]) -> list[str]:
    return [f"{k}: {json.dumps(old.get(k))} then, {json.dumps(new.get(k))} now"
            for k in sorted(set(old) | set(new)) if k not in skip and old.get(k) != new.get(k)]


def _is(value: object, kind: str) -> bool:
    if isinstance(value, bool):
        return False  # JSON's true is not the number 1
    return {INTEGER: isinstance(value, int),
            NUMBER: isinstance(value, (int, float)) and math.isfinite(value),  # 1e400 is inf
            TEXT: isinstance(value, str), OBJECT: isinstance(value, dict),
            LIST: isinstance(value, list)}[kind]


def _shown(value: object) -> str:
    return json.dumps(value)[:40]


def line_problem(line: object) -> str | None:
    """What is wrong with one run line as the summary reads it, or None."""
    if not isinstance(line, dict):
        return f"a run line is a JSON object, not {_shown(line)}"
    for name, kind in LINE_FIELDS.items():
        if name not in line:
            return f"the run line has no '{name}'"
        if not _is(line[name], kind):
            return f"'{name}' must be {kind}, not {_shown(line[name])}"
    for name, kind in OPTIONAL_FIELDS.items():
        value = line.get(name)
        if name in line and not (_is(value, kind) or value is None and kind != OBJECT):
            return f"'{name}' must be {kind}, not {_shown(value)}"
    if line["verdict"] not in VERDICTS:
        return f"'verdict' must be one of {', '.join(VERDICTS)}, not {_shown(line['verdict'])}"
    if line["run"] < 0:
        return f"'run' must be >= 0, not {line['run']}"
    for key, level in line["perturbation"].items():
        if not _is(level, NUMBER):
            return f"'perturbation' must give numbers, not {_shown(level)} for '{key}'"
    return None


def _no_constant(word: str) -> float:
    raise ValueError(f"{word} is not a number JSON allows")


def _parse(text: bytes) -> object:
    """One line's JSON: UTF-8, at most MAX_JSON_DEPTH deep, no NaN or Infinity."""
    if files.too_deep(text, MAX_JSON_DEPTH):
        raise ValueError(f"lists and objects nested more than {MAX_JSON_DEPTH} deep")
    try:
        decoded = text.rstrip(b"\n").decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 text (byte {exc.start + 1} of the line)") from None
    try:
        return json.loads(decoded, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise ValueError(f"column {exc.colno}: not JSON ({exc.msg})") from None


DAMAGED = ("the record was edited or damaged: delete that line (and any after it that are "
           "damaged) to run those runs again, or choose another --out")


def _lines(path: Path) -> Iterator[tuple[int, bytes, int]]:
    """(number, text, end offset) of each complete line, streamed; a line cut off by a kill
    (no newline at the end of the file) is not one. A special file is refused unread."""
    try:
        fh = files.open_regular(path)
    except OSError as exc:
        raise StoreError(f"{path}: cannot resume from it: {exc.strerror or exc}; move it "
                         "away or choose another --out") from None
    with fh:
        end = 0
        for number in itertools.count(1):
            text = fh.readline(MAX_RECORD_LINE_BYTES + 1)
            if not text.endswith(b"\n"):
                if len(text) > MAX_RECORD_LINE_BYTES:
                    raise StoreError(f"{path}:{number}: a line longer than "
                                     f"{MAX_RECORD_LINE_BYTES:,} bytes; {DAMAGED}")
                return  # the end, or a last line cut off by a kill
            end += len(text)
            yield number, text, end


def _read(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]], int]:
    """Header, complete run lines (each checked), and the byte length of the complete part
    of the file; a StoreError naming the first bad line."""
    head: dict[str, Any] | None = None
    results: list[dict[str, Any]] = []
    end = 0
    for number, text, through in _lines(path):
        end = through
        try:
            line = _parse(text)
        except ValueError as exc:
            raise StoreError(f"{path}:{number}: {exc}; " + (DAMAGED if head else
                             "this is not a campaign record: choose another --out")) from None
        if head is None:
            head = _header(path, line)
            continue
        problem = line_problem(line)
        if problem is not None:
            raise StoreError(f"{path}:{number}: {problem}; {DAMAGED}")
        assert isinstance(line, dict)
        results.append(line)
    if head is None:
        raise StoreError(f"{path}:1: no campaign header; this is not a campaign record: "
                         "choose another --out")
    return head, results, end


def _header(path: Path, line: object) -> dict[str, Any]:
    if not isinstance(line, dict) or "swarmspec_campaign" not in line:
        raise StoreError(f"{path}:1: no campaign header; this is not a campaign record: "
                         "choose another --out")
    if line["swarmspec_campaign"] != FORMAT:
        raise StoreError(f"{path}:1: a campaign record of format "
                         f"{json.dumps(line['swarmspec_campaign'])[:20]}, which this swarmspec "
                         f"(format {FORMAT}) does not read; choose another --out")
    return line


class Store:
    """Appends run lines to `DIR/runs.jsonl`; knows which runs are already there."""

    def __init__(self, out: Path, head: Mapping[str, Any], *, resume: bool) -> None:
        self.path = out / FILE
        self.results: list[dict[str, Any]] = []
        self.changed: tuple[str, ...] = ()
        """What --resume changed in the header (`RESUMABLE`), in words."""
        self._head: dict[str, Any] | None = None
        if self.path.exists():
            self._reopen(dict(head), resume)
        else:
            self._head = dict(head)  # written with the first run: a failed start leaves nothing
        self.resumed = len(self.results)
        self.done = {line_key(r) for r in self.results}
        self._file: TextIO | None = None

    def _reopen(self, head: dict[str, Any], resume: bool) -> None:
        if not resume:
            raise StoreError(f"{self.path} already holds a campaign; pass --resume to finish "
                             "it, or choose another --out")
        old, results, end = _read(self.path)
        new = json.loads(json.dumps(head))
        differ = _differences(old, new, skip=(*IGNORED, *RESUMABLE))
        if differ:
            raise StoreError(f"{self.path}: --resume needs the same campaign, but "
                             + "; ".join(differ) + " (choose another --out for a new one)")
        self.changed = tuple(_differences(old, new, skip=IGNORED))
        if self.changed or end != self.path.stat().st_size:
            # never truncated in place: the new header and the complete lines replace the
            # file at once, so a full disk leaves the record as it was
            self._rewrite(new if self.changed else None, end)
        self.results = results

    def _rewrite(self, head: dict[str, Any] | None, end: int) -> None:
        """Replace the record by its first `end` bytes, the header replaced by `head` if
        given, streamed."""
        with files.open_regular(self.path) as old, files.replacing(self.path) as out:
            first = old.readline(MAX_RECORD_LINE_BYTES + 1)
            out.write(first if head is None else
                      json.dumps(head, sort_keys=True).encode("utf-8") + b"\n")
            left = end - len(first)
            while left > 0:
                chunk = old.read(min(left, 1 << 20))
                if not chunk:
                    break
                out.write(chunk)
                left -= len(chunk)

    def append(self, line: Mapping[str, Any]) -> None:
        """Write one run's line and make it durable before the next one."""
        if self._file is None:
            if self._head is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                files.write_text(self.path, json.dumps(self._head, sort_keys=True) + "\n")
            self._file = self.path.open("a", encoding="utf-8")
        self._file.write(json.dumps(line, sort_keys=True) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.results.append(dict(line))
        self.done.add(line_key(line))

    def close(self) -> None:
        if self._file is not None:
            self._file.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
