"""The GR(1) back ends side by side on the same abstraction: bdd (swarmspec's fixpoint on
dd/CUDD, the default), omega (omega's own solver and transducer), explicit (numpy) and TuLiP.

Each mission is abstracted once (front end, DFTS, QP feasibility: untimed, shared), then
every back end solves it in this process, `--repeat` times (the median is reported, CPU
seconds of this process). The missions: the paper's case, its ten-input variant
(specs/paper_signals.swarm), and N x N maps in the paper's shape (`synthesis.generate`).
The verdicts must agree; a disagreement is printed and makes the exit status 1. bdd's time
includes extracting the explicit strategy; omega's includes building its transducer;
TuLiP's includes its strategy. A back end whose game is above its limit (explicit), or
that is not asked to run (TuLiP beyond `--tulip-sizes`), shows "-".

    python benchmarks/backends.py --sizes 8 16 32 64 --tulip-sizes 8 16

Prints a table and writes benchmarks/results/backends.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from synthesis import generate  # noqa: E402  (the benchmark's own mission generator)

from swarmspec import pipeline  # noqa: E402
from swarmspec.abstraction.feasibility import Abstraction, abstract  # noqa: E402
from swarmspec.mission import Mission  # noqa: E402
from swarmspec.source import SourceFile  # noqa: E402
from swarmspec.synthesis import GameTooLarge, SynthesisResult, synthesize  # noqa: E402

BACKENDS = ("bdd", "omega", "explicit", "tulip")


def mission_of(name: str, text: str) -> Mission:
    mission = pipeline.lint_source(SourceFile(name, text)).mission
    if mission is None:
        raise SystemExit(f"{name}: the mission does not lint clean")
    return mission


def timed(run: Callable[[], SynthesisResult], repeat: int) -> dict[str, Any]:
    """The median CPU time of `repeat` runs, and the (last) verdict."""
    seconds, result = [], None
    for _ in range(repeat):
        start = time.process_time()
        result = run()
        seconds.append(time.process_time() - start)
    assert result is not None
    return {"cpu_s": round(statistics.median(seconds), 4), "realizable": result.realizable}


def row(name: str, mission: Mission, repeat: int, with_tulip: bool) -> dict[str, Any]:
    abstraction: Abstraction = abstract(mission)
    found: dict[str, Any] = {"mission": name, "states": abstraction.dfts.num_states}
    for backend in BACKENDS:
        found[backend] = None
        if backend == "tulip" and not with_tulip:
            continue
        run = partial(synthesize, mission, backend, cross_check=False, abstraction=abstraction)
        try:
            found[backend] = timed(run, repeat)
        except GameTooLarge:
            pass
    verdicts = {found[b]["realizable"] for b in BACKENDS if found[b] is not None}
    found["agree"] = len(verdicts) == 1
    return found


def cell(entry: dict[str, Any] | None) -> str:
    return "-" if entry is None else f"{entry['cpu_s']:.3f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[8, 16, 32, 64])
    parser.add_argument("--tulip-sizes", type=int, nargs="*", default=[8, 16])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--output", type=Path, default=HERE / "results" / "backends.json")
    args = parser.parse_args()
    # TuLiP takes minutes past 16 x 16 and on the ten inputs of paper_signals
    missions = [(p, (ROOT / p).read_text("utf-8"), p.endswith("paper_case.swarm"))
                for p in ("specs/paper_case.swarm", "specs/paper_signals.swarm")]
    missions += [(f"{n} x {n}", generate(n), n in args.tulip_sizes) for n in args.sizes]
    rows = [row(name, mission_of(name, text), args.repeat, tulip)
            for name, text, tulip in missions]
    print(f"{'mission':<28} {'states':>7} " + " ".join(f"{b + ' s':>10}" for b in BACKENDS)
          + "  verdicts")
    for r in rows:
        print(f"{r['mission']:<28} {r['states']:>7} "
              + " ".join(f"{cell(r[b]):>10}" for b in BACKENDS)
              + ("  agree" if r["agree"] else "  DISAGREE"))
    document = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                            "python": platform.python_version()},
                "repeat": args.repeat, "rows": rows}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    temporary = args.output.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(document, indent=1) + "\n", "utf-8")
    os.replace(temporary, args.output)
    return 0 if all(r["agree"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
