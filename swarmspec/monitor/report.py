"""What the monitor found: findings, one row per check, and the report's text and JSON.

`ok` is True iff there is no finding of severity "failure"; `exit_code` turns
that into 0 / 1.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field

from swarmspec.limits import MAX_FINDINGS_PER_CHECK

FAILURE, WARNING, EXCUSED, INFO = "failure", "warning", "excused", "info"
SEVERITIES = (FAILURE, WARNING, EXCUSED, INFO)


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
    text: str
    assumption: bool
    visits: int
    longest_gap_steps: int
    longest_gap_seconds: float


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
    """0 only when everything holds (warnings allowed), else 1."""
    return 0 if report.ok else 1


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
    n_fail = len(report.failures())
    lines.append("")
    lines.append("monitor: the run satisfies the mission" if report.ok else
                 f"monitor: {n_fail} failure(s)")
    return "\n".join(lines)


def _finding_line(f: Finding) -> str:
    where = []
    if f.step is not None:
        where.append(f"step {f.step}")
    if f.time is not None:
        where.append(f"t={f.time:.2f}s")
    at = f" ({', '.join(where)})" if where else ""
    return f"{f.severity}[{f.kind}]{at}: {f.message}"


def report_json(report: MonitorReport) -> dict[str, object]:
    def clean(v: float) -> float | None:
        # JSON has no infinity (the obstacle clearance is inf when no robot came near one)
        return round(v, 6) if math.isfinite(v) else None

    return {
        "ok": report.ok,
        "assumption_broken_at": report.assumption_broken_at,
        "checks": [{"check": r.check, "result": r.result, "detail": r.detail}
                   for r in report.rows],
        "findings": [f.to_json() for f in report.findings],
        "liveness": [{"text": s.text, "assumption": s.assumption, "visits": s.visits,
                      "longest_gap_steps": s.longest_gap_steps,
                      "longest_gap_seconds": clean(s.longest_gap_seconds)}
                     for s in report.liveness],
        "stats": {k: clean(v) for k, v in report.stats.items()},
        "certified_share_per_letter": [None if s is None else round(s, 4)
                                       for s in report.certified],
    }
