"""Formation switches with the robot-to-slot assignment against the fixed numbering.

For every shipped spec, with `assignment="optimal"` (the default: least total squared
distance, at every new target) and with `assignment="fixed"` (robot i always takes slot i,
as in the paper, TuLiP and LTLMoP): how many switches the feasibility stage drops, the
strategy's size, and, over every kind of switch whose nominal assignment is not the
identity, simulated from the worst-case starts of the feasibility stage in free space:
the longest switch, the share of control steps under the fixed-time certificate, and the
closest two robots come.

    python benchmarks/assignment.py   # a table, and benchmarks/results/assignment.json
"""

import json
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from swarmspec import pipeline  # noqa: E402
from swarmspec.abstraction.moves import MoveChecker, worst_starts  # noqa: E402
from swarmspec.controller.runtime import slot_assignment  # noqa: E402
from swarmspec.mission import Mission  # noqa: E402

SPECS = ("paper_case", "paper_case_strict", "corridor_shaft", "warehouse", "search_rescue",
         "corridor", "shaft_goal")
RESULTS = ROOT / "benchmarks" / "results" / "assignment.json"


def switches(mission: Mission) -> dict[str, float]:
    """The free-space switches (formation f -> g, f's nominal assignment to g not the
    identity) from every worst-case start: longest, certified share, closest robots."""
    checker = MoveChecker(mission)
    identity = tuple(range(mission.params.robots))
    cell = mission.start.cells[0]
    longest, certified, steps, closest, kinds = 0.0, 0, 0, np.inf, 0
    for f in mission.formations:
        for g in mission.formations:
            a, b = (cell, f.name), (cell, g.name)
            slots = np.asarray(g.offsets, dtype=float)
            if f is g or slot_assignment(checker.refinement.nominal(a), slots,
                                         identity) == identity:
                continue
            kinds += 1
            for start in worst_starts(mission, a, b):
                trace = checker.simulate(checker.start_positions(a, start), a, b, None, None)
                out = trace.outcome
                longest = max(longest, out.arrived if out.arrived is not None else np.inf)
                certified += out.modes[0]
                steps += sum(out.modes)
                x = trace.x
                i, j = np.triu_indices(x.shape[1], 1)
                if x.size:
                    closest = min(closest, float(np.linalg.norm(x[:, i] - x[:, j],
                                                                axis=2).min()))
    return {"switch_kinds": kinds, "longest_switch_s": longest,
            "certified_share": certified / steps if steps else 1.0,
            "closest_robots_m": closest}


def row(spec: str, assignment: str) -> dict[str, object]:
    checked = pipeline.lint_file(ROOT / "specs" / f"{spec}.swarm")
    assert checked.mission is not None
    mission = replace(checked.mission, params=replace(checked.mission.params,
                                                      assignment=assignment))
    result = pipeline.synthesize(replace(checked, mission=mission))
    moves = result.abstraction
    assert moves is not None  # pipeline.synthesize writes it
    return {"spec": spec, "assignment": assignment, "realizable": result.realizable,
            "dropped": moves.pruned_moves,
            "recovered": moves.recovered_switches,
            "strategy_nodes": result.strategy_nodes, **switches(mission)}


def assignment_time(robots: int, repeat: int = 400) -> float:
    """Median wall time [us] of one `slot_assignment` (run once per new target, never per
    control step) on random positions and slots."""
    rng = np.random.default_rng(robots)
    identity = tuple(range(robots))
    times = []
    for _ in range(repeat):
        x, slots = rng.normal(size=(robots, 2)), rng.normal(size=(robots, 2))
        t0 = time.perf_counter()
        slot_assignment(x, slots, identity)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def main() -> int:
    rows = [row(spec, a) for spec in SPECS for a in ("fixed", "optimal")]
    timing = {r: assignment_time(r) for r in (3, 10, 50)}
    print(f"{'spec':18} {'numbering':9} {'real.':>5} {'dropped':>7} {'nodes':>5} "
          f"{'kinds':>5} {'longest s':>9} {'certified':>9} {'closest m':>9}")
    for r in rows:
        print(f"{r['spec']:18} {r['assignment']:9} {'yes' if r['realizable'] else 'no':>5} "
              f"{r['dropped']:>7} {r['strategy_nodes']:>5} {r['switch_kinds']:>5} "
              f"{r['longest_switch_s']:>9.2f} {r['certified_share']:>9.1%} "
              f"{r['closest_robots_m']:>9.3f}")
    print("\none assignment (once per new target, not per control step): " + ", ".join(
        f"r = {r}: {us:.0f} us" for r, us in timing.items()))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"benchmark": "robot-to-slot assignment",
                                   "machine": platform.platform(), "rows": rows,
                                   "assignment_us": timing}, indent=1) + "\n", "utf-8")
    print(f"\nwrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
