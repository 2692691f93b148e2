"""The checks that need the abstraction or synthesis, as `lint` and `check` run them.

They run on save (and on open), in a process of their own (`schedule.SaveChecks`), so
that typing never waits for them, a newer save or edit can stop them at once, and they end
with the server (`lifeline`).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection

from swarmspec import pipeline
from swarmspec.diagnostics import Diagnostic, Note, Span, error
from swarmspec.lsp import lifeline
from swarmspec.source import SourceFile
from swarmspec.synthesis import SynthesisResult

UNREALIZABLE = "unrealizable"
"""The code of the diagnostic saying `check` found the mission unrealizable."""
CHECK_SOURCE = "swarmspec check"
NICENESS = 10
"""Added to a check process's niceness: on a busy machine the server's own work (diagnostics
as you type, requests) runs first."""


@dataclass(frozen=True)
class Outcome:
    """What the save-time checks found: `lint`'s diagnostics (the abstraction's included)
    and, for a mission without errors, `check`'s verdict as diagnostics."""

    diagnostics: tuple[Diagnostic, ...]
    verdict: tuple[Diagnostic, ...]
    summary: str


def run(name: str, text: str) -> Outcome:
    t0 = time.perf_counter()
    checked = pipeline.lint_source(SourceFile(name, text))
    if not checked.ok:
        return Outcome(checked.diagnostics, (), "not checked: the mission has errors")
    result = pipeline.synthesize(checked)
    seconds = time.perf_counter() - t0
    sizes = f"{result.states} states, {result.edges} edges"
    if result.realizable:
        return Outcome(checked.diagnostics, (), f"realizable ({sizes}, strategy of "
                                                f"{result.strategy_nodes} nodes) in "
                                                f"{seconds:.1f} s")
    return Outcome(checked.diagnostics, unrealizable(checked, result),
                   f"unrealizable ({sizes}) in {seconds:.1f} s")


def unrealizable(checked: pipeline.Checked, result: SynthesisResult) -> tuple[Diagnostic, ...]:
    """One error on each guarantee of the unrealizable core (or on the start, or line 1)."""
    why = result.explanation
    mission = checked.mission
    assert why is not None and mission is not None
    message = f"the mission is unrealizable: {why.message}"
    if not why.core:
        span = mission.start.span if "start" in why.kind else Span.point(mission.file, 1, 1)
        return (error(UNREALIZABLE, message, span),)
    return tuple(error(UNREALIZABLE, message, clause.span, notes=[
        Note("also in the unrealizable core", other.span)
        for other in why.core if other is not clause]) for clause in why.core)


def run_in_child(conn: Connection, life: Connection, kill_with_parent: bool, name: str,
                 text: str) -> None:
    """`run` in a child process: the outcome goes back over `conn`; the process ends when
    the server does (`lifeline.hold`), and yields the processor to it (typing comes first)."""
    lifeline.hold(life, kill_with_parent=kill_with_parent)
    if hasattr(os, "nice"):  # Unix
        os.nice(NICENESS)
    try:
        conn.send(run(name, text))
    except Exception as exc:  # noqa: BLE001 (the editor gets a message, not a dead pipe)
        conn.send(Outcome((), (), f"internal error: {type(exc).__name__}: {exc}"))
    finally:
        conn.close()
