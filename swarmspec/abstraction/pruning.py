"""Why the moves the feasibility stage dropped make a mission unrealizable, and the fix.

Called when synthesis fails on the pruned DFTS but succeeds on the geometric one: the drops
are the cause. It names the goal regions the start can no longer reach and the most common
reason among the dropped moves, with the settle_time or max_speed that would keep them
(`timing.needed`, found with the controller's own code).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass

from swarmspec.abstraction.dfts import Dfts
from swarmspec.abstraction.feasibility import Abstraction, Edge, Failure
from swarmspec.abstraction.timing import needed
from swarmspec.mission import Mission

State = tuple[tuple[int, int], str]


@dataclass(frozen=True)
class Cause:
    """The dropped moves as the reason a mission is unrealizable."""

    unreachable: tuple[str, ...]
    """Regions of the failing guarantees that the start can no longer reach at all."""
    reason: str
    """"slow", "stuck" or "handover": the most common reason among the dropped moves."""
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
    a, b = edge
    count = f"{reasons[reason]} of the {len(pruned.edges)} dropped moves"
    if reason == "slow":
        message, fix = _slow(mission, edge, failure, count)
    elif reason == "stuck":
        message = (f"{count} leave the swarm stuck, e.g. {_kind(edge)} at {a[0]} from "
                   f"{failure.start}: the robots block each other or a wall of the move's box")
        fix = ("give the robots room to pass each other: offsets that need no crossing, "
               "larger cells, or a smaller separation")
    else:
        message = (f"{count} start with robots outside their box, e.g. {_kind(edge)} from "
                   f"{a[0]} to {b[0]}: arriving from {failure.start}, under the box of the "
                   f"move before, they never enter the box of this one")
        fix = "give the formation more room in its cells: smaller offsets or larger cells"
    return Cause(lost, reason, message, fix)


def _slow(mission: Mission, edge: Edge, failure: Failure, count: str) -> tuple[str, str]:
    p = mission.params
    a, b = edge
    took = failure.outcome.arrived
    start = failure.origin
    settle = needed(mission, a, b, start, "settle_time") if start else None
    speed = needed(mission, a, b, start, "max_speed") if start else None
    what = (f"a {failure.outcome.distance:.2f} m move at {p.max_speed:g} m/s"
            if a[1] == b[1] else _kind(edge))
    timing = "does not arrive in time" if took is None else f"takes {took:.2f} s"
    message = (f"{count} are too slow: {what} ({a[0]} -> {b[0]}, from {failure.start}) "
               f"{timing}")
    if settle is not None:
        message += f"; it needs settle_time >= {settle:.2f} s, the mission sets " \
                   f"{p.settle_time:g} s"
    fixes = []
    if settle is not None:
        fixes.append(f"set settle_time >= {settle:.2f}")
    if speed is not None:
        fixes.append(f"max_speed >= {speed:.3g}")
    fix = " or ".join(fixes) or ("neither a longer settle_time nor a higher max_speed lets "
                                 "it arrive: give the swarm more room")
    return message, fix
