"""`swarmspec check FILE`: is the mission realizable? Sizes and per-stage times.

On a terminal, a run longer than a second shows its stage and progress on one
stderr line (redrawn in place, erased at the end); `--format json` reports the
per-stage times, the cross-check's outcome and the peak memory.
"""

from __future__ import annotations

import argparse
import resource
import sys
import threading
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any, TextIO

from swarmspec import pipeline
from swarmspec.cli.common import (
    EXIT_CANNOT_RUN,
    EXIT_ERRORS,
    EXIT_OK,
    add_command,
    add_format,
    load,
    print_why,
    warn_if_vacuous,
)
from swarmspec.cli.output import Output, envelope
from swarmspec.synthesis import BACKENDS, GameTooLarge, InternalError, SynthesisResult

if TYPE_CHECKING:
    from swarmspec.synthesis.reasons import Reason

EXAMPLES = """\
examples:
  swarmspec check specs/paper_case.swarm
  swarmspec check --backend tulip specs/paper_case.swarm
  swarmspec check --format json - < mission.swarm
exit status: 0 realizable, 1 unrealizable or errors, 2 cannot run
"""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "check", "synthesize a strategy: is the mission realizable?", run,
                    EXAMPLES)
    p.add_argument("file", metavar="FILE", help="a .swarm file, or - for standard input")
    p.add_argument("--backend", choices=tuple(BACKENDS), default="bdd",
                   help="; ".join(f"{name}: {b.description}" for name, b in BACKENDS.items()))
    add_format(p)


class ProgressLine:
    """The current stage on one line of `stream`, redrawn by a ticker thread, shown only on
    a terminal and only once the run has taken longer than `delay` seconds."""

    def __init__(self, stream: TextIO | None = None, delay: float = 1.0,
                 every: float = 0.25) -> None:
        stream = sys.stderr if stream is None else stream
        self.stream, self.delay, self.every = stream, delay, every
        self.enabled = bool(getattr(stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.text = "front end"
        self.width = 0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def __call__(self, stage: str, detail: str) -> None:
        self.text = f"{stage}: {detail}" if detail else stage

    def __enter__(self) -> ProgressLine:
        if self.enabled:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        with self._lock:
            if self.width:
                self.stream.write("\r" + " " * self.width + "\r")
                self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(self.every):
            elapsed = time.perf_counter() - self.t0
            if elapsed < self.delay:
                continue
            line = f"swarmspec check: {self.text} ({elapsed:.0f} s)"
            with self._lock:
                if self._stop.is_set():
                    return
                self.stream.write("\r" + line.ljust(self.width))
                self.stream.flush()
                self.width = max(self.width, len(line))


@envelope("check")
def run(args: argparse.Namespace, out: Output) -> int:
    """Synthesize; exit 0 realizable, 1 unrealizable or errors, 2 cannot run."""
    t0 = time.perf_counter()
    with ProgressLine() as progress:
        checked = load(args.file, out, args.stdin_filename, assumptions=True)
        if isinstance(checked, int):
            return checked
        path = checked.source.name
        try:
            final, result = pipeline.synthesize_abstraction(checked, backend=args.backend,
                                                            progress=progress)
            reason = None
            if not result.realizable:
                t1 = time.perf_counter()
                found = pipeline.diagnose(checked, final, result, progress).diagnosis
                reason = None if found is None else found.reason
                result = replace(result, timings={**result.timings,
                                                  "diagnose": time.perf_counter() - t1})
        except (ImportError, GameTooLarge) as exc:
            return out.cannot_run(f"the {args.backend} back end cannot run: {exc}")
        except InternalError as exc:
            print(f"internal error: {exc}", file=sys.stderr)
            out.error = f"internal error: {exc}"
            return EXIT_CANNOT_RUN
    total = time.perf_counter() - t0
    if out.json:
        out.result = report(path, result, total)
        out.result["reason"] = None if reason is None else reason_json(reason)
    else:
        print_report(path, result, total, reason)
    return EXIT_OK if result.realizable else EXIT_ERRORS


def print_report(path: str, result: SynthesisResult, total: float | None = None,
                 reason: Reason | None = None) -> None:
    verdict = "realizable" if result.realizable else "unrealizable"
    print(f"{path}: {verdict} ({result.backend} back end)")
    if reason is not None:
        print(f"  reason: {reason.line} (swarmspec explain {path}: the counter-play)")
    print(f"  transition system: {result.states} states, {result.edges} edges")
    moves = result.abstraction
    if moves is not None and moves.pruned_moves:
        print(f"    ({moves.pruned_moves} geometrically possible moves dropped: the controller "
              "does not carry them out within settle_time from the stage's worst-case "
              "arrivals)")
    if moves is not None and moves.reshuffled_switches:
        print(f"    ({moves.reshuffled_switches} formation switches re-assign robots to slots; "
              f"{moves.recovered_switches} of them the controller carries out only that way, "
              "not with robot i in slot i)")
    if result.cross_check is not None:
        print(f"  cross-check with the explicit game: {result.cross_check}")
    if result.realizable:
        print(f"  strategy: {result.strategy_nodes} nodes")
        warn_if_vacuous(path, result)
    else:
        print_why(result, sys.stdout)
        print_pruning(result)
    print(f"  time: {time_line(result.timings, total)}")


def time_line(timings: dict[str, float], total: float | None) -> str:
    """Each stage's seconds, then the total; what the stages leave out of the total
    (reading the file, loading the back end, printing) is shown as "other", so the line adds
    up."""
    parts = [f"{k} {v:.3f} s" for k, v in timings.items()]
    if total is None:
        return ", ".join(parts)
    other = total - sum(timings.values())
    if other >= 0.0005:
        parts.append(f"other {other:.3f} s")
    return f"{', '.join(parts)}; total {total:.3f} s"


def print_pruning(result: SynthesisResult) -> None:
    """When the dropped moves are why the mission is unrealizable: which goal region the
    start lost, the main reason and the fix."""
    cause = None if result.abstraction is None else result.abstraction.pruning
    if cause is None:
        return
    lost = cause.unreachable
    head = (f"the dropped moves are the cause: the start can no longer reach "
            f"{', '.join(repr(r) for r in lost)}" if lost else "the dropped moves are the cause")
    print(f"  {head}")
    print(f"    {cause.message}")
    print(f"    fix: {cause.fix}")


def reason_json(reason: Reason) -> dict[str, Any]:
    """The reason class of an unrealizable mission, as `check` and `explain` report it."""
    return {"class": reason.kind, "title": reason.title, "message": reason.message,
            "cells": [list(c) for c in reason.cells], "formations": list(reason.formations),
            "lines": [s.to_json() for s in reason.spans]}


def peak_memory_mb() -> float:
    """The process's peak resident memory so far, in MiB (Linux reports KiB)."""
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)


def report(path: str, result: SynthesisResult, total: float | None = None) -> dict[str, Any]:
    """The JSON report of `check --format json`."""
    why = result.explanation
    moves = result.abstraction
    return {
        "file": path, "realizable": result.realizable, "backend": result.backend,
        "dfts": {"states": result.states, "edges": result.edges},
        "strategy_nodes": result.strategy_nodes, "timings": result.timings,
        "pruned_moves": 0 if moves is None else moves.pruned_moves,
        "reshuffled_switches": 0 if moves is None else moves.reshuffled_switches,
        "recovered_switches": 0 if moves is None else moves.recovered_switches,
        "pruning": None if moves is None or moves.pruning is None else moves.pruning.to_json(),
        "total_seconds": None if total is None else round(total, 4),
        "peak_memory_mb": peak_memory_mb(),
        "cross_check": result.cross_check,
        "explanation": None if why is None else {
            "kind": why.kind, "message": why.message,
            "core": [{"file": c.span.file, "line": c.span.line, "column": c.span.column,
                      "text": c.text} for c in why.core]},
    }
