"""Closed-loop real-time factor: simulated seconds per wall second.

Runs the generated controller module of a mission (default: the paper mission) in the
simulator at dt = 0.01 with the mission's scenario (specs/scenarios/<stem>.json) or
random inputs, and, in the same run and on the same loop, the paper's way of solving the
QP: CasADi Opti + ipopt rebuilt at every step (benchmarks/baselines/paper_ipopt.py),
swapped in for the controller's QP solver. The baseline is slow, so it runs a shorter
horizon; the real-time factor is comparable across horizons.

    python benchmarks/simulate.py                      # paper mission, 60 s (+ 3 s baseline)
    python benchmarks/simulate.py --quick              # 20 s (+ 1 s baseline)
    python benchmarks/simulate.py specs/warehouse.swarm

Prints a table and writes benchmarks/results/simulate.json. Target: >= 100x real time.
"""

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.baselines.paper_ipopt import solve_paper_ipopt  # noqa: E402
from swarmspec import monitor  # noqa: E402
from swarmspec.codegen import emit as compiler  # noqa: E402
from swarmspec.frontend import load  # noqa: E402
from swarmspec.locations import cache_dir  # noqa: E402
from swarmspec.mission import Mission  # noqa: E402
from swarmspec.simulation.simulate import (  # noqa: E402
    Environment,
    RandomEnvironment,
    import_file,
    load_scenario,
    simulate,
)
from swarmspec.synthesis import synthesize  # noqa: E402

TARGET = 100.0


class IpoptQp:
    """The paper's per-step Opti + ipopt solve behind the controller's QP interface."""

    def __init__(self, module: ModuleType, params: Any) -> None:
        self.module = module
        self.params = params

    def solve(self, positions: np.ndarray, waypoint: Any, offsets: np.ndarray,
              free_box: Any = None) -> Any:
        u, d1, d2, ok = solve_paper_ipopt(self.params, positions, waypoint, offsets, free_box)
        return self.module.QpResult(u, d1, d2, ok, "ok" if ok else "ipopt failed", 0.0)


def environment(spec: Path, mission: Mission) -> Environment:
    scenario = spec.parent / "scenarios" / f"{spec.stem}.json"
    return load_scenario(scenario, mission) if scenario.is_file() else RandomEnvironment(0)


def run_once(module: ModuleType, mission: Mission, spec: Path, duration: float, dt: float,
             baseline: bool) -> dict[str, Any]:
    controller_class = module.Controller
    if baseline:
        class Baseline(controller_class):  # type: ignore[misc, valid-type]
            def __init__(self, **overrides: object) -> None:
                super().__init__(**overrides)
                self.qp = self.refinement.qp = IpoptQp(module, self.params)
        module.Controller = Baseline
    try:
        start = time.perf_counter()
        run = simulate(module, mission, environment(spec, mission), duration=duration, dt=dt)
        wall = time.perf_counter() - start
    finally:
        module.Controller = controller_class
    report = monitor.check(mission, run, require_liveness=False)
    return {
        "solver": "ipopt (Opti, rebuilt per step)" if baseline else
        f"swarmspec ({mission.params.solver})",
        "simulated_s": duration, "dt_s": dt, "wall_s": round(wall, 3),
        "real_time_factor": round(duration / wall, 1),
        "per_step_us": round(1e6 * wall / round(duration / dt), 1),
        "abstract_steps": len(run.word) - 1, "qp_failures": run.qp_failures,
        "monitor_ok": report.ok,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("spec", nargs="?", default=str(ROOT / "specs" / "paper_case.swarm"))
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "simulate.json"))
    args = parser.parse_args()
    spec = Path(args.spec)
    mission = load(spec).mission
    assert mission is not None, f"{spec} has errors"
    synthesis = synthesize(mission)
    assert synthesis.strategy is not None, f"{spec} is unrealizable"
    # the whole module: the baseline swaps its Controller and builds its QpResult
    module = import_file(compiler.cached_module(mission, synthesis.strategy, cache_dir()))
    duration = 20.0 if args.quick else 60.0
    rows = [min((run_once(module, mission, spec, duration, args.dt, False)
                 for _ in range(args.repeat)), key=lambda r: r["wall_s"])]
    rows.append(run_once(module, mission, spec, 1.0 if args.quick else 3.0, args.dt, True))
    header = f"{'controller':<34} {'sim s':>6} {'wall s':>8} {'x real time':>12} " \
             f"{'us/step':>9} {'steps':>6} {'QP fails':>8} {'monitor':>8}"
    print(f"closed loop of {spec.name}, dt = {args.dt} s ({platform.machine()}, "
          f"{platform.python_version()})")
    print(header)
    for r in rows:
        print(f"{r['solver']:<34} {r['simulated_s']:>6g} {r['wall_s']:>8.3f} "
              f"{r['real_time_factor']:>12.1f} {r['per_step_us']:>9.1f} "
              f"{r['abstract_steps']:>6} {r['qp_failures']:>8} "
              f"{'ok' if r['monitor_ok'] else 'FAIL':>8}")
    speedup = rows[0]["real_time_factor"] / rows[1]["real_time_factor"]
    verdict = "PASS" if rows[0]["real_time_factor"] >= TARGET else "FAIL"
    print(f"target >= {TARGET:g}x real time: {verdict}; {speedup:.0f}x faster than the "
          "per-step ipopt baseline")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"spec": spec.name, "rows": rows, "speedup": round(speedup, 1),
                               "target": TARGET, "pass": verdict == "PASS"}, indent=1)
                   + "\n", encoding="utf-8")
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
