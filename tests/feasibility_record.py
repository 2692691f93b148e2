"""What the QP feasibility stage decides about a mission, as plain JSON: the moves `prune`
drops and why, the moves the paper's loop (`refine`) drops after synthesis and why, and the
verdict. tests/golden/feasibility/ holds these records for the shipped specs and campaign
missions, taken before the stage was made faster: a faster stage must decide the same."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path
from typing import Any

from swarmspec import pipeline, synthesis
from swarmspec.abstraction import feasibility
from swarmspec.abstraction.feasibility import Pruned
from swarmspec.controller.program import Edge
from swarmspec.source import SourceFile

ROOT = Path(__file__).resolve().parent.parent

SPECS = ("contract_example", "corridor", "corridor_slow", "paper_signals", "search_rescue",
         "shaft_goal", "warehouse", "warehouse_2m")
"""specs/ but the paper's map (paper_case*, being redrawn) and specs/unrealizable/."""
CAMPAIGN = tuple(range(24))
"""Seeds of benchmarks/campaign.py's missions, as the campaign runs them."""
HURRIED = {30: 7, 31: 8, 33: 11, 34: 9, 35: 8, 36: 6, 37: 7, 38: 8, 39: 6, 40: 8, 42: 6, 43: 8,
           48: 6, 50: 6, 52: 6, 53: 9}
"""Seed -> factor: campaign missions run with settle_time divided by the factor, chosen so
that some of their moves drop and others do not (38: all of them)."""


def _campaign_module() -> Any:
    """benchmarks/campaign.py (a script, not a package: loaded by path)."""
    spec = importlib.util.spec_from_file_location("campaign", ROOT / "benchmarks" / "campaign.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def hurried(text: str, factor: int) -> str:
    """The mission with settle_time divided by `factor`."""
    def divided(m: re.Match[str]) -> str:
        return f"settle_time {float(m.group(1)) / factor:.3g}"
    return re.sub(r"settle_time ([0-9.]+)", divided, text)


def _edge(edge: Edge) -> str:
    (a, f), (b, g) = edge
    return f"{a} {f} -> {b} {g}"


def _dropped(pruned: Pruned, skip: frozenset[Edge] = frozenset()) -> list[dict[str, object]]:
    out = []
    for e, f in zip(pruned.edges, pruned.failures, strict=True):
        if e in skip:
            continue
        o: Any = f.outcome
        out.append({"edge": _edge(e), "reason": f.reason, "start": f.start,
                    "context": f.context, "arrived": o.arrived, "stuck": o.stuck,
                    "handover": o.handover, "distance": round(o.distance, 9)})
    return out


def record(text: str, name: str) -> dict[str, Any]:
    """The stage's decisions on one mission (see the module docstring)."""
    checked = pipeline.lint_source(SourceFile(name, text))
    mission = checked.mission
    assert mission is not None, f"{name} has errors"
    first = feasibility.abstract(mission, checked.dfts)
    final, result = feasibility.refine(first, lambda a: synthesis.synthesize(
        mission, "bdd", False, a))
    return {"mission": name, "pruned": _dropped(first.pruned),
            "reshuffled": first.pruned.reshuffled, "recovered": first.pruned.recovered,
            "verified": _dropped(final.pruned, frozenset(first.pruned.edges)),
            "rounds": final.pruned.rounds, "realizable": result.realizable}


def missions() -> list[tuple[str, str]]:
    """(name, text) of every mission of the golden."""
    campaign = _campaign_module()
    out = [(f"{s}.swarm", (ROOT / "specs" / f"{s}.swarm").read_text("utf-8")) for s in SPECS]
    out += [(f"campaign_{seed}.swarm", campaign.mission_text(seed)) for seed in CAMPAIGN]
    out += [(f"campaign_{seed}_hurried.swarm", hurried(campaign.mission_text(seed), factor))
            for seed, factor in HURRIED.items()]
    return out


def dump(record: dict[str, Any]) -> str:
    """The record as JSON, one dropped move a line (so that a changed decision is one line
    of the diff)."""
    lines = ["{"]
    for k, (key, value) in enumerate(sorted(record.items())):
        end = "," if k < len(record) - 1 else ""
        if isinstance(value, list) and value:
            items = [f"    {json.dumps(v, sort_keys=True)}" for v in value]
            lines += [f"  {json.dumps(key)}: [", ",\n".join(items), f"  ]{end}"]
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value)}{end}")
    return "\n".join(lines + ["}", ""])
