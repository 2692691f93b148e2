"""Why the moves the feasibility stage dropped make a mission unrealizable, and the fix.

Called when synthesis fails on the pruned DFTS but succeeds on the geometric one: the drops
are the cause. It names the goal regions the start can no longer reach and the most common
reason among the dropped moves, with the settle_time or max_speed that would keep them
(`timing.needed`, found with the controller's own code).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass

from swarmspec.abstraction.dfts import Dfts
from swarmspec.abstraction.explain import why_missing, why_missing_edge
from swarmspec.abstraction.feasibility import Abstraction, Failure, FailureReason
from swarmspec.abstraction.moves import Start, worst_starts
from swarmspec.abstraction.timing import SearchStopped, deadline, model_cause, needed
from swarmspec.controller.program import Edge, State
from swarmspec.limits import MAX_FIX_SEARCH_SECONDS, MAX_SEARCHED_SETTLE_TIME
from swarmspec.mission import Mission


@dataclass(frozen=True)
class Cause:
    """The dropped moves as the reason a mission is unrealizable."""

    unreachable: tuple[str, ...]
    """Regions of the failing guarantees that the start can no longer reach at all."""
    reason: FailureReason
    """The most common reason among the dropped moves."""
    message: str
    fix: str

    def to_json(self) -> dict[str, object]:
        return {"unreachable": list(self.unreachable), "reason": self.reason,
                "message": self.message, "fix": self.fix}


def reachable(d: Dfts, starts: Iterable[State]) -> set[State]:
    """The states of `d` reachable from `starts` along its edges."""
    seen = {s for s in starts if d.has_state(*s)}
    work = list(seen)
    while work:
        for _, nxt in d.successors(work.pop()):
            if nxt not in seen:
                seen.add(nxt)
                work.append(nxt)
    return seen


def _kind(edge: Edge) -> str:
    (a, f), (b, g) = edge
    return f"a move in formation '{f}'" if f == g else f"a switch from '{f}' to '{g}'"


def explain(mission: Mission, abstraction: Abstraction, regions: Iterable[str]) -> Cause:
    """Why the pruned moves make the mission unrealizable (see the module docstring)."""
    starts = [(cell, mission.start.formation) for cell in mission.start.cells]
    before = {s[0] for s in reachable(abstraction.geometric, starts)}
    after = {s[0] for s in reachable(abstraction.dfts, starts)}
    lost = tuple(name for name in dict.fromkeys(regions)
                 if (cells := mission.region(name).cells & before) and not cells & after)
    pruned = abstraction.pruned
    reasons = Counter(f.reason for f in pruned.failures)
    reason = reasons.most_common(1)[0][0]
    edge, failure = max(((e, f) for e, f in zip(pruned.edges, pruned.failures, strict=True)
                         if f.reason == reason), key=lambda item: item[1].outcome.distance)
    count = f"{reasons[reason]} of the {len(pruned.edges)} dropped moves"
    overall = settle_for_all(mission, abstraction) if reason == FailureReason.SLOW else None
    message, fix = describe(mission, edge, failure, count, overall)
    return Cause(lost, reason, message, fix)


def settle_for_all(mission: Mission, abstraction: Abstraction) -> float | None:
    """The settle_time that keeps every move the stage dropped as too slow (the largest
    `timing.needed` over the groups of alike moves among them), or
    None when some kind cannot be kept by a settle_time or the search ran out of time
    (`limits.MAX_FIX_SEARCH_SECONDS`). Fixing only the move that blocks
    first would leave the next one: the suggestion is meant to hold when written."""
    from swarmspec.abstraction.moves import MoveChecker

    checker = MoveChecker(mission)
    # moves alike in formations, direction and box (relative to the cell) need the same
    # settle_time: one search per such group
    groups: dict[tuple[object, ...], tuple[Edge, Failure]] = {}
    for edge, failure in zip(abstraction.pruned.edges, abstraction.pruned.failures,
                             strict=True):
        if failure.reason != FailureReason.SLOW or failure.origin is None:
            continue
        (c0, r0), (c1, r1) = edge[0][0], edge[1][0]
        box = checker.box(*edge)
        groups.setdefault((edge[0][1], edge[1][1], c1 - c0, r1 - r0,
                           *checker.relative(edge[0], box, box)), (edge, failure))
    until = deadline()
    try:
        needs = [needed(mission, *edge, _starts(mission, edge, failure), "settle_time", until)
                 for edge, failure in groups.values()]
    except SearchStopped:
        return None
    if not needs or any(n is None or n == math.inf for n in needs):
        return None
    return max(n for n in needs if n is not None)


def _starts(mission: Mission, edge: Edge, failure: Failure) -> list[Start]:
    """The start that failed first, then the stage's other worst starts: a value that lets
    the move arrive from all of them is one the stage keeps the move with."""
    start = failure.origin
    assert start is not None
    return [start, *(s for s in worst_starts(mission, *edge) if s != start)]


def _search(mission: Mission, edge: Edge, starts: list[Start], key: str
            ) -> tuple[float | None, bool]:
    """`timing.needed` of `key` for `edge` from `starts` within the search's time budget,
    and whether the budget ran out first (then the value is None)."""
    if not starts:
        return None, False
    try:
        return needed(mission, *edge, starts, key, deadline()), False
    except SearchStopped:
        return None, True


def describe(mission: Mission, edge: Edge, failure: Failure, count: str = "this move",
             overall: float | None = None) -> tuple[str, str]:
    """(why the QP stage dropped `edge`, the fix), `count` naming the moves meant;
    `overall`: the settle_time that keeps every move dropped as too slow (`settle_for_all`)."""
    a, b = edge
    if failure.reason == FailureReason.SLOW:
        return _slow(mission, edge, failure, count, overall)
    if failure.reason == FailureReason.STUCK:
        return (f"{count}: the swarm gets stuck, e.g. {_kind(edge)} at {a[0]} from "
                f"{failure.start}: the robots block each other or a wall of the move's box",
                "give the robots room to pass each other: offsets that need no crossing, "
                "larger cells, or a smaller separation")
    return (f"{count}: robots start outside their box, e.g. {_kind(edge)} from {a[0]} to "
            f"{b[0]}: arriving from {failure.start}, under the box of the move before, they "
            "never enter the box of this one",
            "give the formation more room in its cells: smaller offsets or larger cells")


@dataclass(frozen=True)
class PrunedKind:
    """The dropped moves of one kind (a move in a formation, or a switch), with the QP
    stage's reason for one of them."""

    kind: str
    edges: tuple[Edge, ...]
    reason: FailureReason
    message: str
    fix: str

    def to_json(self) -> dict[str, object]:
        return {"kind": self.kind, "reason": self.reason, "message": self.message,
                "fix": self.fix, "moves": [[list(a[0]), a[1], list(b[0]), b[1]]
                                           for a, b in self.edges]}


def kinds(mission: Mission, abstraction: Abstraction, edges: Iterable[Edge]
          ) -> tuple[PrunedKind, ...]:
    """`edges` (dropped moves) grouped by kind, each kind with the reason of its farthest
    failure."""
    failures = dict(zip(abstraction.pruned.edges, abstraction.pruned.failures, strict=True))
    groups: dict[str, list[Edge]] = {}
    for e in edges:
        groups.setdefault(_kind(e), []).append(e)
    out = []
    for kind, group in groups.items():
        edge = max(group, key=lambda e: failures[e].outcome.distance)
        n = len(group)
        message, fix = describe(mission, edge, failures[edge],
                                f"{n} dropped move{'s' if n > 1 else ''}")
        out.append(PrunedKind(kind, tuple(group), failures[edge].reason, message, fix))
    return tuple(out)


def _up(x: float, decimals: int) -> str:
    """x rounded up to `decimals` decimals: a value written as printed still suffices."""
    scale = 10.0 ** decimals
    return f"{math.ceil(x * scale - 1e-9) / scale:g}"


def _slow(mission: Mission, edge: Edge, failure: Failure, count: str,
          overall: float | None = None) -> tuple[str, str]:
    p = mission.params
    a, b = edge
    took = failure.outcome.arrived
    start = failure.origin
    starts = _starts(mission, edge, failure) if start else []
    settle, settle_stopped = _search(mission, edge, starts, "settle_time")
    speed, speed_stopped = _search(mission, edge, starts, "max_speed")
    what = (f"a {failure.outcome.distance:.2f} m move at {p.max_speed:g} m/s"
            if a[1] == b[1] else _kind(edge))
    timing = "does not arrive in time" if took is None else f"takes {took:.2f} s"
    where = f"at {a[0]}" if a[0] == b[0] else f"{a[0]} -> {b[0]}"
    message = (f"{count}: too slow, {what} ({where}, from {failure.start}) "
               f"{timing}")
    cause = model_cause(mission, a, b, starts) if start else None
    if cause is not None:
        message += f"; the robot model is the cause: with {cause} it is too slow, " \
                   "ideal robots arrive in time"
    if settle == math.inf:
        tried = max(MAX_SEARCHED_SETTLE_TIME, p.settle_time)
        message += f"; even settle_time {tried:g} s, the longest tried, is not enough"
    elif settle is not None:
        message += f"; it needs settle_time >= {_up(settle, 2)} s, the mission sets " \
                   f"{p.settle_time:g} s"
    if overall is not None and settle is not None and overall > settle:
        message += f"; settle_time >= {_up(overall, 2)} s keeps every move dropped as too slow"
        settle = overall
    stopped = [key for key, flag in (("settle_time", settle_stopped),
                                      ("max_speed", speed_stopped)) if flag]
    if stopped:
        message += f"; the search for a {' or '.join(stopped)} that fixes it stopped after " \
                   f"{MAX_FIX_SEARCH_SECONDS:g} s"
    fixes = []
    if settle is not None and settle != math.inf:
        fixes.append(f"set settle_time >= {_up(settle, 2)}")
    if speed is not None:
        fixes.append(f"max_speed >= {_up(speed, 2 - math.floor(math.log10(speed)))}")
    if fixes:
        fix = " or ".join(fixes)
    elif stopped:
        fix = "a longer settle_time or a higher max_speed (the search ran out of time)"
    elif settle == math.inf:
        fix = (f"a settle_time far beyond {max(MAX_SEARCHED_SETTLE_TIME, p.settle_time):g} s, "
               "or a max_speed that suits the cells")
    else:
        fix = ("neither a longer settle_time nor a higher max_speed lets it arrive: give the "
               "swarm more room")
    return message, fix


@dataclass(frozen=True)
class Presence:
    """Whether a state or a move is in the abstraction synthesis solves, and if not, why."""

    status: str
    """"present", "geometry" (the robots do not fit), "only" (an `only` rule forbids it) or
    "pruned" (the QP stage dropped the move)."""
    message: str
    fix: str | None = None

    def to_json(self) -> dict[str, object]:
        return {"status": self.status, "message": self.message, "fix": self.fix}


def _absent(reason: str) -> Presence:
    only = reason.startswith("line ") or ": line " in reason
    return Presence("only" if only else "geometry", reason)


def presence(mission: Mission, abstraction: Abstraction, src: State, dst: State | None = None
             ) -> Presence:
    """Why the state `src` (or, with `dst`, the move src -> dst) is absent, or that it is
    present (`explain.why_missing`, `explain.why_missing_edge` and the QP stage's record)."""
    if dst is None:
        reason = why_missing(mission, *src)
        if reason is None:
            return Presence("present", f"the state ({src[0][0]},{src[0][1]}) {src[1]} is in "
                                       "the transition system")
        return _absent(reason)
    reason = why_missing_edge(mission, src, dst)
    if reason is not None:
        return _absent(reason)
    failures = dict(zip(abstraction.pruned.edges, abstraction.pruned.failures, strict=True))
    if (src, dst) in failures:
        message, fix = describe(mission, (src, dst), failures[src, dst],
                                "the QP stage dropped this move")
        return Presence("pruned", message, fix)
    return Presence("present", "the move is in the transition system synthesis solves")
