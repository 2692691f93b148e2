"""Runtime monitor: does a recorded run satisfy its mission?

`check(mission, run)` reads only the resolved `Mission` and the `Run` record
(`record.py`); it shares no code with synthesis, the strategy or the QP, and
evaluates formulas with its own semantics (`semantics.py`), so a bug there
cannot hide itself here. It checks two layers:

  * the abstract word, the letters with the inputs read when each was chosen
    (`word.py`: record, start, init, assumptions, safety, only, liveness);
  * the physical run, the sampled trajectory (`physical.py`: separation,
    obstacles, boundary, speed, motion, settle, arrival, qp, certificate).

From the first transition whose inputs break an assumption on, a violated
guarantee is only "excused" (GR(1): no obligation); physical checks are never
excused. `ok` is True iff there is no finding of severity "failure"
(`report.py`). The verdict (`report.judge`) is what a finite run can tell:
satisfied, violated with a witness, or inconclusive with the liveness clauses
it cannot judge; `exit_code` turns it into 0 / 1 / 3 (the `swarmspec monitor`
command is `cli/monitor.py`; 2 is its "cannot read").
"""

from __future__ import annotations

from dataclasses import replace

from swarmspec.mission import Mission
from swarmspec.monitor import word
from swarmspec.monitor.physical import (
    GEOMETRY_TOLERANCE,
    PHYSICAL_CHECKS,
    SETTLE_ALLOWANCE,
    SPEED_TOLERANCE,
    Stats,
    certified_shares,
)
from swarmspec.monitor.report import (
    CHECK_ORDER,
    EXCUSED,
    EXIT_CODES,
    FAILURE,
    INCONCLUSIVE,
    INFO,
    SATISFIED,
    SEVERITIES,
    VIOLATED,
    WARNING,
    CheckRow,
    Finding,
    Findings,
    LivenessStat,
    MonitorReport,
    Verdict,
    exit_code,
    judge,
    render_table,
    report_json,
)
from swarmspec.monitor.semantics import holds
from swarmspec.monitor.word import different_mission, liveness_horizon, moves
from swarmspec.record import Run

__all__ = ["CHECK_ORDER", "EXCUSED", "EXIT_CODES", "FAILURE", "GEOMETRY_TOLERANCE",
           "INCONCLUSIVE", "INFO", "SATISFIED", "SETTLE_ALLOWANCE", "SEVERITIES",
           "SPEED_TOLERANCE", "VIOLATED", "WARNING", "CheckRow", "Finding", "LivenessStat",
           "MonitorReport", "Verdict", "check",
           "different_mission", "exit_code", "holds", "liveness_horizon", "moves", "render_table",
           "report_json"]


def check(mission: Mission, run: Run, require_liveness: bool | None = None) -> MonitorReport:
    """Check a recorded run against its mission, in CHECK_ORDER (see the module docstring)."""
    found = Findings()
    if not word.check_record(mission, run, found):
        return _judged(found.report())  # the other checks would misread such a record
    # computed first: init, safety and liveness are excused from the first break on
    breaks = word.assumption_breaks(mission, run.word)
    broken_at = breaks[0].step if breaks else None
    word.check_start(mission, run, found)
    word.check_init(mission, run, found, broken_at)
    word.check_assumptions(mission, run, found, breaks)
    word.check_safety(mission, run, found, broken_at)
    word.check_only(mission, run, found)
    liveness = word.check_liveness(mission, run, found, broken_at, require_liveness)
    stats: Stats = {}
    for physical_check in PHYSICAL_CHECKS:
        stats.update(physical_check(mission, run, found))
    return _judged(found.report(liveness, broken_at, stats, certified_shares(run)))


def _judged(report: MonitorReport) -> MonitorReport:
    return replace(report, verdict=judge(report))

