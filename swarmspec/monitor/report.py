"""What the monitor found: findings, one row per check, the verdict, and the report's text
and JSON.

`ok` is True iff there is no finding of severity "failure". The verdict
(`judge`) is what a finite run can tell: satisfied, violated (with a
witness) or inconclusive (with the liveness clauses it cannot judge);
`exit_code` turns it into 0 / 1 / 3 (2 is the command line's: the run or the
mission cannot be read).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field

from swarmspec.limits import MAX_FINDINGS_PER_CHECK

FAILURE, WARNING, EXCUSED, INFO = "failure", "warning", "excused", "info"
SEVERITIES = (FAILURE, WARNING, EXCUSED, INFO)

SATISFIED, VIOLATED, INCONCLUSIVE = "satisfied", "violated", "inconclusive"
EXIT_CODES = {SATISFIED: 0, VIOLATED: 1, INCONCLUSIVE: 3}
"""Verdict -> exit status of `swarmspec monitor` and `simulate` (2: cannot read or run)."""


CHECK_ORDER = ("record", "start", "init", "assumptions", "safety", "only", "liveness",
               "separation", "obstacles", "boundary", "speed", "motion", "settle", "arrival",
               "qp", "certificate")


@dataclass(frozen=True)
class Finding:
    kind: str
    """The check that produced it (one of CHECK_ORDER)."""
    severity: str
    message: str
    time: float | None = None
    step: int | None = None

    def to_json(self) -> dict[str, object]:
        return {"kind": self.kind, "severity": self.severity, "message": self.message,
                "time": self.time, "step": self.step}


@dataclass(frozen=True)
class CheckRow:
    check: str
    result: str
    """"ok", "fail", "warn" or "excused"."""
    detail: str


@dataclass(frozen=True)
class LivenessStat:
    """How a liveness clause fared in the run: its visits and waits (a wait runs from the
    start or a visit to the next visit, or to the end of the run)."""

    text: str
    assumption: bool
    visits: int
    longest_gap_steps: int
    longest_gap_seconds: float
    """The longest wait, the one at the end of the run included."""
    waiting_steps: int = 0
    waiting_seconds: float = 0.0
    """The wait at the end of the run: since the last visit, or the whole run."""
    longest_met_seconds: float | None = None
    """The longest wait that ended in a visit (None: never visited)."""

    @property
    def clause(self) -> str:
        return f"{'assume' if self.assumption else 'guarantee'} {' '.join(self.text.split())}"

    @property
    def pending(self) -> bool:
        """The run ended waiting for it longer than for any visit it saw (or it was never
        visited): the run cannot tell whether it would have come."""
        return self.longest_met_seconds is None or \
            self.waiting_seconds > self.longest_met_seconds

    def summary(self) -> str:
        """Visits and waits, in one line."""
        if self.longest_met_seconds is None:
            return f"never met in {self.waiting_seconds:.1f} s ({self.waiting_steps} steps)"
        return (f"{self.visits} visit(s), longest wait {self.longest_gap_seconds:.1f} s "
                f"({self.longest_gap_steps} steps), {self.waiting_seconds:.1f} s waiting at "
                "the end" + (f", longer than any wait that ended in a visit "
                             f"({self.longest_met_seconds:.1f} s)" if self.pending else ""))


@dataclass(frozen=True)
class Verdict:
    """What a finite run can tell about the mission (docs/semantics.md, section 8)."""

    kind: str
    """SATISFIED, VIOLATED or INCONCLUSIVE."""
    reason: str
    witness: Finding | None = None
    """Violated: the earliest failure."""
    pending: tuple[LivenessStat, ...] = ()
    """Inconclusive: the liveness guarantees the run cannot judge, and the liveness
    assumptions it never saw met."""

    def line(self) -> str:
        """The report's last line."""
        return f"monitor: {self.kind}: {self.reason}"


@dataclass(frozen=True)
class MonitorReport:
    ok: bool
    findings: tuple[Finding, ...]
    rows: tuple[CheckRow, ...]
    liveness: tuple[LivenessStat, ...] = ()
    assumption_broken_at: int | None = None
    """First transition k (k -> k+1; 0 also for letter 0) whose inputs broke an assumption."""
    stats: dict[str, float] = field(default_factory=dict)
    certified: tuple[float | None, ...] = ()
    """Per letter: the share of its control steps under the fixed-time certificate."""
    verdict: Verdict | None = None
    """None only for a report built by hand (`monitor.check` always judges)."""

    def failures(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.severity == FAILURE)

    def of(self, kind: str) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.kind == kind)

    def row(self, check: str) -> CheckRow:
        return next(r for r in self.rows if r.check == check)


class Findings:
    """Collects the checks' findings (at most MAX_FINDINGS_PER_CHECK each) and rows."""

    def __init__(self) -> None:
        self._findings: list[Finding] = []
        self._rows: dict[str, CheckRow] = {}
        self._counts: dict[str, int] = {}

    def add(self, kind: str, severity: str, message: str, time: float | None = None,
            step: int | None = None) -> None:
        n = self._counts.get(kind, 0)
        self._counts[kind] = n + 1
        if n < MAX_FINDINGS_PER_CHECK:
            self._findings.append(Finding(kind, severity, message,
                                          None if time is None else float(time), step))
        elif n == MAX_FINDINGS_PER_CHECK:
            self._findings.append(Finding(kind, INFO, f"further '{kind}' findings omitted"))

    def row(self, check: str, detail: str) -> None:
        """The check's summary row; its result is the worst severity it found."""
        severities = {f.severity for f in self._findings if f.kind == check}
        if FAILURE in severities:
            result = "fail"
        elif WARNING in severities:
            result = "warn"
        elif EXCUSED in severities:
            result = "excused"
        else:
            result = "ok"
        self._rows[check] = CheckRow(check, result, detail)

    def report(self, liveness: Sequence[LivenessStat] = (), broken_at: int | None = None,
               stats: dict[str, float] | None = None,
               certified: Sequence[float | None] = ()) -> MonitorReport:
        """Rows and findings in CHECK_ORDER, findings of one check by step, then time."""
        rows = tuple(self._rows[c] for c in CHECK_ORDER if c in self._rows)
        ok = not any(f.severity == FAILURE for f in self._findings)
        order = {c: i for i, c in enumerate(CHECK_ORDER)}
        findings = sorted(self._findings, key=lambda f: (order.get(f.kind, 99),
                                                         -1 if f.step is None else f.step,
                                                         f.time or 0.0))
        return MonitorReport(ok, tuple(findings), rows, tuple(liveness), broken_at,
                             dict(stats or {}), tuple(certified))


def exit_code(report: MonitorReport) -> int:
    """0 satisfied (warnings allowed), 1 violated, 3 inconclusive (EXIT_CODES)."""
    if report.verdict is None:
        return EXIT_CODES[SATISFIED if report.ok else VIOLATED]
    return EXIT_CODES[report.verdict.kind]


def render_table(report: MonitorReport, findings: int = 20) -> str:
    """The summary table, then up to `findings` findings (failures first)."""
    width = max((len(r.check) for r in report.rows), default=5)
    lines = [f"{'check':<{width}}  result   detail", f"{'-' * width}  -------  {'-' * 40}"]
    for r in report.rows:
        result = {"fail": "FAIL", "warn": "warn", "excused": "excused"}.get(r.result, "ok")
        parts = [p for line in r.detail.split("; ") for p in textwrap.wrap(line, 88)] \
            if len(r.detail) > 88 else [r.detail]
        lines.append(f"{r.check:<{width}}  {result:<7}  {parts[0]}")
        lines.extend(f"{'':<{width}}  {'':<7}  {p}" for p in parts[1:])
    rank = {FAILURE: 0, WARNING: 1, EXCUSED: 2, INFO: 3}
    shown = sorted(report.findings, key=lambda f: rank.get(f.severity, 9))[:findings]
    if shown:
        lines.append("")
        lines.extend(_finding_line(f) for f in shown)
        if len(report.findings) > findings:
            lines.append(f"... {len(report.findings) - findings} more finding(s)")
    if report.liveness:
        lines.append("")
        lines.append("liveness, as far as the run goes (guarantees, then the environment's "
                     "assumptions):")
        lines.extend(f"  {s.clause}: {s.summary()}"
                     for s in sorted(report.liveness, key=lambda s: s.assumption))
    lines.append("")
    if report.verdict is not None:
        lines.append(report.verdict.line())
    else:
        lines.append("monitor: the run satisfies the mission" if report.ok else
                     f"monitor: {len(report.failures())} failure(s)")
    return "\n".join(lines)


def _finding_line(f: Finding) -> str:
    return f"{f.severity}[{f.kind}]{_place(f)}: {f.message}"


def _place(f: Finding) -> str:
    """' (step k, t=..s)', or '' for a finding of the whole run."""
    where = []
    if f.step is not None:
        where.append(f"step {f.step}")
    if f.time is not None:
        where.append(f"t={f.time:.2f}s")
    return f" ({', '.join(where)})" if where else ""


def _clean(v: float) -> float | None:
    # JSON has no infinity (the obstacle clearance is inf when no robot came near one)
    return round(v, 6) if math.isfinite(v) else None


def report_json(report: MonitorReport) -> dict[str, object]:
    return {
        "ok": report.ok,
        "assumption_broken_at": report.assumption_broken_at,
        "checks": [{"check": r.check, "result": r.result, "detail": r.detail}
                   for r in report.rows],
        "findings": [f.to_json() for f in report.findings],
        "verdict": None if report.verdict is None else verdict_json(report.verdict),
        "liveness": [liveness_json(s) for s in report.liveness],
        "stats": {k: _clean(v) for k, v in report.stats.items()},
        "certified_share_per_letter": [None if s is None else round(s, 4)
                                       for s in report.certified],
    }


def liveness_json(s: LivenessStat) -> dict[str, object]:
    return {"text": s.text, "assumption": s.assumption, "visits": s.visits,
            "longest_gap_steps": s.longest_gap_steps,
            "longest_gap_seconds": _clean(s.longest_gap_seconds),
            "waiting_steps": s.waiting_steps, "waiting_seconds": _clean(s.waiting_seconds),
            "longest_met_seconds": None if s.longest_met_seconds is None
            else _clean(s.longest_met_seconds),
            "pending": s.pending}


def verdict_json(v: Verdict) -> dict[str, object]:
    return {"kind": v.kind, "reason": v.reason,
            "witness": None if v.witness is None else v.witness.to_json(),
            "pending": [s.clause for s in v.pending], "exit_code": EXIT_CODES[v.kind]}


# -- the verdict ----------------------------------------------------------------------
# The verdict: what a finite run can tell about an infinite-horizon GR(1) mission.
#
#   * violated: some check failed (a finding of severity "failure"); the witness is the
#     earliest one. Safety, the physics and the start are decided on the prefix itself.
#   * satisfied: nothing failed, and either the inputs broke an assumption (GR(1) owes
#     nothing from there on, and physical checks are never excused) or every liveness
#     guarantee is judged: it was visited, and the run ended no longer after its last visit
#     than the longest wait for it the run saw end in a visit.
#   * inconclusive: nothing failed, but some liveness guarantee is pending (never visited, or
#     waited for at the end longer than ever before): the run stopped before it could tell
#     whether the swarm would get there. The verdict names those guarantees with their
#     waits, and the liveness assumptions the run never saw met (the swarm may be waiting
#     for the environment).
#
# docs/semantics.md, section 8, says why a roboticist may accept this rule.


def judge(report: MonitorReport) -> Verdict:
    """The verdict on a report's findings and liveness statistics."""
    failures = report.failures()
    if failures:
        # a malformed record first (the rest misreads it), then the earliest in the run
        witness = min(failures, key=lambda f: (f.kind != "record", f.time is None,
                                               f.time or 0.0, f.step or 0))
        return Verdict(VIOLATED, f"{len(failures)} failure(s); the first: [{witness.kind}]"
                                 f"{_place(witness)}: {witness.message}", witness)
    if report.assumption_broken_at is not None:
        return Verdict(SATISFIED, "nothing failed, and the inputs broke an assumption at "
                                  f"step {report.assumption_broken_at}: the mission owes "
                                  "nothing from there on")
    waiting = tuple(s for s in report.liveness if not s.assumption and s.pending)
    if not waiting:
        judged = any(not s.assumption for s in report.liveness)
        return Verdict(SATISFIED, "the run satisfies the mission" + (
            " (every liveness guarantee was met again within its longest wait)" if judged
            else ""))
    unmet = tuple(s for s in report.liveness if s.assumption and s.visits == 0)
    reason = "nothing failed, but the run ended waiting for " + "; ".join(
        f"'{s.clause}' ({s.summary()})" for s in waiting)
    if unmet:
        reason += ("; the environment never met " + ", ".join(f"'{s.clause}'" for s in unmet)
                   + ", so the swarm may be waiting for it")
    else:
        reason += ": a longer run can tell"
    return Verdict(INCONCLUSIVE, reason, None, waiting + unmet)

