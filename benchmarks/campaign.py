"""Robustness campaign: does every mission `check` calls realizable execute in closed loop?

Random missions in the spirit of the paper's case (a grid with ~18 % obstacles, a home and a
goal cell, a battery input, `always eventually (goal & F)` and `always eventually battery`)
that vary what the paper keeps fixed: grid 4-9 x 4-9, cells 0.5-3 m, 2-6 robots in line /
column / ring formations, max_speed 0.5-5 cells/s, settle_time 1.5-6 s. Each mission is
checked, compiled and simulated (`--duration` s, the seeded random environment) and the run
is judged by the monitor: clean, or broken with the failing checks as causes (a QP stop
counts as broken too).

Mission k is generated from seed k alone, so two pipelines see the same missions:

    python benchmarks/campaign.py --count 500                  # this tree
    python benchmarks/campaign.py --count 500 --tree /tmp/base --label before
                                                              # another checkout's swarmspec
    python benchmarks/campaign.py --report after before        # the table of both

Results are JSON lines, one per mission (benchmarks/results/campaign-<label>.jsonl); a run
skips the seeds already there, so it can be stopped and resumed, or split into chunks
(`--first`, `--count`). The table is printed and written to benchmarks/results/campaign.json.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"


# -- the missions -----------------------------------------------------------------------------

def _formation(kind: str, robots: int, cell: float, radius: float, fill: float
               ) -> list[tuple[float, float]]:
    """Offsets (centred) of a line / column / ring of `robots` filling the fraction `fill`
    of the room one cell has for it."""
    import math
    if kind == "ring" and robots >= 3:
        rho = fill * (cell / 2 - radius)
        return [(round(rho * math.cos(2 * math.pi * k / robots + math.pi / 2), 4) + 0.0,
                 round(rho * math.sin(2 * math.pi * k / robots + math.pi / 2), 4) + 0.0)
                for k in range(robots)]
    spacing = fill * (cell - 2 * radius) / max(robots - 1, 1)
    along = [round((k - (robots - 1) / 2) * spacing, 4) for k in range(robots)]
    if kind == "column":
        return [(0.0, a) for a in along]
    return [(a, 0.0) for a in along]


def _min_pair(offsets: list[tuple[float, float]]) -> float:
    import math
    return min(math.dist(p, q) for k, p in enumerate(offsets) for q in offsets[k + 1:])


def mission_text(seed: int) -> str:
    """The campaign's mission number `seed` (deterministic in `seed` alone)."""
    rng = random.Random(seed)
    cols, rows = rng.randint(4, 9), rng.randint(4, 9)
    cell = round(rng.uniform(0.5, 3.0), 2)
    robots = rng.randint(2, 6)
    kinds = sorted(rng.sample(["line", "column", "ring"], rng.randint(2, 3)))
    if robots < 3 and "ring" in kinds:
        kinds.remove("ring")
        kinds = kinds or ["line", "column"]
    forms = {k: _formation(k, robots, cell, 0.04 * cell, rng.uniform(0.5, 0.95))
             for k in kinds}
    closest = min(_min_pair(f) for f in forms.values())
    separation = round(0.8 * closest, 4)
    radius = round(min(0.04 * cell, 0.35 * closest), 4)
    speed = round(rng.uniform(0.5, 5.0) * cell, 3)
    settle = round(rng.uniform(1.5, 6.0), 2)
    cells = [(c, r) for r in range(rows) for c in range(cols)]
    home, goal = rng.sample(cells, 2)
    obstacles = {c for c in cells if rng.random() < 0.18} - {home, goal}
    glyph = {home: "H", goal: "G"}
    lines = ["  " + " ".join(glyph.get((c, r), "#" if (c, r) in obstacles else ".")
                             for c in range(cols)) for r in reversed(range(rows))]
    goal_form = rng.choice(kinds)
    start_form = rng.choice(kinds)
    form_lines = [f"formation {k} = " + " ".join(f"({x:g}, {y:g})" for x, y in forms[k])
                  for k in kinds]
    return "\n".join([
        f"mission campaign_{seed}",
        f"workspace {cols} x {rows} cell {cell:g}",
        "map", *lines, "end",
        "legend", "  H = home", "  G = goal", "end",
        "swarm", f"  robots {robots}", f"  radius {radius:g}", f"  separation {separation:g}",
        f"  max_speed {speed:g}", "end",
        *form_lines,
        "input battery : bool = true",
        f"start home {start_form}",
        "assume always (!battery & home -> next battery)",
        "assume always (!battery & !home -> next !battery)",
        f"guarantee always eventually (goal & {goal_form})",
        "guarantee always eventually battery",
        "control", f"  settle_time {settle:g}", "end", "",
    ])


# -- one mission ------------------------------------------------------------------------------

def _source(name: str, text: str) -> Any:
    try:
        from swarmspec.source import SourceFile  # type: ignore[import-not-found]
    except ImportError:
        from swarmspec.diagnostics import SourceFile
    return SourceFile(name, text)


def run_one(seed: int, duration: float, work: Path) -> dict[str, Any]:
    """Check, compile, simulate and monitor mission `seed`; one JSON-able record."""
    from swarmspec import pipeline
    from swarmspec.simulation.simulate import RandomEnvironment

    text = mission_text(seed)
    record: dict[str, Any] = {"seed": seed}
    t0 = time.perf_counter()
    checked = pipeline.lint_source(_source(f"campaign_{seed}.swarm", text))
    if not checked.ok or checked.mission is None:
        record.update(verdict="invalid", codes=sorted({d.code for d in checked.diagnostics
                                                      if d.is_error}))
        return record
    record["warnings"] = sorted({d.code for d in checked.diagnostics if not d.is_error})
    result = pipeline.synthesize(checked)
    record["check_s"] = round(time.perf_counter() - t0, 3)
    moves = result.abstraction
    assert moves is not None  # pipeline.synthesize writes it
    record["pruned"] = moves.pruned_moves
    record["rounds"] = moves.feasibility_rounds
    record["reshuffled"] = moves.reshuffled_switches
    record["recovered"] = moves.recovered_switches
    if not result.realizable or result.strategy is None:
        why = result.explanation
        record.update(verdict="unrealizable", explanation=why.kind if why else None,
                      cause=moves.pruning.reason if moves.pruning else None)
        return record
    out = work / f"run_{seed}"
    t1 = time.perf_counter()
    sim = pipeline.simulate(checked.mission, result.strategy, RandomEnvironment(seed), out,
                            duration=duration, dt=0.01)
    run, report = sim.run, sim.report
    causes = sorted({f.kind for f in report.failures()})
    if run.qp_failures:
        causes = sorted({*causes, "qp-stop"})
    counts = run.qp_mode_counts() if hasattr(run, "qp_mode_counts") else None
    record.update(
        verdict="realizable", clean=not causes, causes=causes, sim_s=round(
            time.perf_counter() - t1, 3), steps=len(run.word) - 1, qp_solves=run.qp_solves,
        qp_stops=run.qp_failures,
        certified=counts["certified"] if counts else None,
        fallbacks=counts["fallback"] if counts else None,
        failures=[f.message for f in report.failures()][:3])
    return record


# -- the table --------------------------------------------------------------------------------

def summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    verdicts = Counter(r["verdict"] for r in records)
    realizable = [r for r in records if r["verdict"] == "realizable"]
    broken = [r for r in realizable if not r["clean"]]
    return {
        "missions": len(records),
        "invalid": verdicts["invalid"],
        "realizable": verdicts["realizable"],
        "unrealizable": verdicts["unrealizable"],
        "clean": len(realizable) - len(broken),
        "broken": len(broken),
        "broken_causes": dict(Counter(c for r in broken for c in r["causes"])),
        "broken_seeds": [r["seed"] for r in broken],
        "unrealizable_causes": dict(Counter(str(r.get("cause") or r.get("explanation"))
                                            for r in records
                                            if r["verdict"] == "unrealizable")),
        "qp_stops": sum(r.get("qp_stops", 0) for r in realizable),
        "certified_share": _share(realizable),
        "check_s_median": _median([r["check_s"] for r in records if "check_s" in r]),
    }


def _share(records: list[dict[str, Any]]) -> float | None:
    solves = sum(r["qp_solves"] for r in records if r.get("certified") is not None)
    certified = sum(r["certified"] for r in records if r.get("certified") is not None)
    return round(certified / solves, 4) if solves else None


def _median(values: list[float]) -> float | None:
    if not values:
        return None
    values = sorted(values)
    return values[len(values) // 2]


def print_table(tables: dict[str, dict[str, Any]]) -> None:
    labels = list(tables)
    keys = ["missions", "invalid", "realizable", "unrealizable", "clean", "broken", "qp_stops",
            "certified_share", "check_s_median"]
    print(f"{'':16}" + "".join(f"{label:>14}" for label in labels))
    for key in keys:
        print(f"{key:16}" + "".join(f"{str(tables[label][key]):>14}" for label in labels))
    for label in labels:
        t = tables[label]
        print(f"\n{label}: broken causes {t['broken_causes'] or '-'}; broken seeds "
              f"{t['broken_seeds'][:20] or '-'}")
        print(f"{label}: unrealizable causes {t['unrealizable_causes'] or '-'}")


def load_records(label: str) -> list[dict[str, Any]]:
    path = RESULTS / f"campaign-{label}.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text("utf-8").splitlines() if line]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--first", type=int, default=0, help="first seed")
    ap.add_argument("--count", type=int, default=20, help="number of missions")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    ap.add_argument("--label", default="after", help="name of this pipeline's results")
    ap.add_argument("--tree", type=Path, help="import swarmspec from this checkout instead")
    ap.add_argument("--report", nargs="*", metavar="LABEL",
                    help="only print the table of these labels (default: the run's label)")
    args = ap.parse_args()
    if args.report:
        tables = {label: summary(load_records(label)) for label in args.report}
        print_table(tables)
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "campaign.json").write_text(json.dumps(
            {"benchmark": "robustness campaign", "tables": tables}, indent=1,
            sort_keys=True) + "\n", "utf-8")
        return 0
    sys.path.insert(0, str((args.tree or ROOT).resolve()))
    done = {r["seed"] for r in load_records(args.label)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"campaign-{args.label}.jsonl"
    with tempfile.TemporaryDirectory(prefix="swarmspec-campaign-") as tmp:
        os.environ.setdefault("SWARMSPEC_HOME", str(Path(tmp) / "home"))
        for seed in range(args.first, args.first + args.count):
            if seed in done:
                continue
            record = run_one(seed, args.duration, Path(tmp))
            shutil.rmtree(Path(tmp) / f"run_{seed}", ignore_errors=True)
            with path.open("a", encoding="utf-8") as out:
                out.write(json.dumps(record, sort_keys=True) + "\n")
            print(f"{seed:5d} {record['verdict']:12} "
                  f"{'' if record.get('clean', True) else 'BROKEN ' + str(record['causes'])}",
                  flush=True)
    records = [r for r in load_records(args.label)
               if args.first <= r["seed"] < args.first + args.count]
    print_table({args.label: summary(records)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
