"""The campaign's record: `runs.jsonl`, one JSON line per finished run, written as runs finish.

Line 1 is the header: what the campaign is (missions with their source and compiled
module hashes, runs, seed, duration, dt, perturbation grid). Every later line is one run
(`worker.run_one`). `--resume` reopens the file, checks the header describes the same
campaign, keeps every complete line and drops a last line cut off by a kill; the runs
whose lines are there are not run again.

The file is only ever appended to, one synced line at a time; the header is written whole
(`swarmspec.files`), and a cut-off last line is dropped by writing the complete lines to a
new file that replaces the record, never by truncating it in place.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

from swarmspec import __version__, files
from swarmspec.campaign.perturb import label
from swarmspec.campaign.spec import RunSpec, Target

FILE = "runs.jsonl"
FORMAT = 1

Key = tuple[str, str, int]


class StoreError(Exception):
    """The run directory cannot hold or continue this campaign (the message says why)."""


def header(targets: Sequence[Target], *, runs: int, seed: int, duration: float, dt: float,
           grid: Mapping[str, Sequence[float]]) -> dict[str, Any]:
    return {
        "swarmspec_campaign": FORMAT, "swarmspec": __version__,
        "missions": [{"name": t.mission.name, "file": t.file,
                      "source_sha256": t.mission.source_sha256,
                      "module_sha256": t.module_sha256} for t in targets],
        "runs": runs, "seed": seed, "duration_s": duration, "dt_s": dt,
        "grid": {k: list(v) for k, v in grid.items()},
    }


def line_key(line: Mapping[str, Any]) -> Key:
    return (str(line["file"]), str(line["point"]), int(line["run"]))


def spec_key(targets: Sequence[Target], spec: RunSpec) -> Key:
    return (targets[spec.mission].file, label(spec.levels), spec.index)


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    return [f"{k}: {json.dumps(old.get(k))} then, {json.dumps(new.get(k))} now"
            for k in sorted(set(old) | set(new)) if k != "swarmspec" and old.get(k) != new.get(k)]


def _read(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]], int]:
    """Header, complete run lines, and the byte length of the complete part of the file."""
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1  # a line without its newline was cut off by a kill
    lines = data[:end].decode("utf-8").splitlines()
    parsed = []
    for number, text in enumerate(lines, start=1):
        try:
            parsed.append(json.loads(text))
        except json.JSONDecodeError as exc:
            raise StoreError(f"{path}:{number}:{exc.colno}: not a campaign line ({exc.msg}); "
                             "the file was edited or is not a campaign record") from None
    if not parsed or not isinstance(parsed[0], dict) or "swarmspec_campaign" not in parsed[0]:
        raise StoreError(f"{path}:1: no campaign header; this is not a campaign record")
    return parsed[0], parsed[1:], end


class Store:
    """Appends run lines to `DIR/runs.jsonl`; knows which runs are already there."""

    def __init__(self, out: Path, head: Mapping[str, Any], *, resume: bool) -> None:
        self.path = out / FILE
        self.results: list[dict[str, Any]] = []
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
        differ = _differences(old, json.loads(json.dumps(head)))
        if differ:
            raise StoreError(f"{self.path}: --resume needs the same campaign, but "
                             + "; ".join(differ) + " (choose another --out for a new one)")
        if end != self.path.stat().st_size:
            # never truncated in place: the complete lines replace the file at once, so a
            # full disk leaves the record as it was
            files.write_bytes(self.path, self.path.read_bytes()[:end])
        self.results = results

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
