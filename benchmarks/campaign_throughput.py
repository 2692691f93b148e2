"""Campaign throughput: runs per second per worker on Dask, against the same runs in one process.

The same planned runs (the paper mission by default, nominal, seeds from --seed) execute
twice in this script: one after another in this process (`Serial`, the baseline), and on
a Dask LocalCluster of --workers single-threaded worker processes (`OnDask`). Cluster start
(and shipping each mission to the workers) is timed apart from the runs. The per-run
results must be identical; the script fails otherwise.

    python benchmarks/campaign_throughput.py                 # 40 runs of 20 s, 2 workers
    python benchmarks/campaign_throughput.py --quick         # 10 runs of 5 s
    python benchmarks/campaign_throughput.py --runs 200 --duration 60 --workers 4

Prints a table and writes benchmarks/results/campaign_throughput.json. What to expect:
runs/s per worker on Dask close to the serial rate (the overhead per run is a task
round trip), so the total rate grows with the workers while there are cores for them.
"""

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from swarmspec import pipeline  # noqa: E402
from swarmspec.campaign.execute import OnDask, Serial  # noqa: E402
from swarmspec.campaign.spec import plan  # noqa: E402
from swarmspec.campaign.worker import UNREPEATABLE  # noqa: E402


def _strip(lines: list[dict[str, Any]]) -> dict[int, str]:
    return {ln["run"]: json.dumps({k: v for k, v in ln.items() if k not in UNREPEATABLE},
                                  sort_keys=True) for ln in lines}


def _row(executor: str, workers: int, lines: list[dict[str, Any]], wall: float,
         setup: float) -> dict[str, Any]:
    """One executor's rates. `mean_run_s` is the wall time inside a run (simulate + monitor)
    and `mean_run_cpu_s` its own CPU time: a rate per worker below 1 / mean_run_s is Dask's
    overhead, a mean_run_s above mean_run_cpu_s is a machine busy with other work."""
    runs = len(lines)
    return {"executor": executor, "workers": workers, "wall_s": round(wall, 3),
            "runs_per_s": round(runs / wall, 3),
            "runs_per_s_per_worker": round(runs / wall / workers, 3),
            "mean_run_s": round(sum(ln["wall_s"] for ln in lines) / runs, 4),
            "mean_run_cpu_s": round(sum(ln["cpu_s"] for ln in lines) / runs, 4),
            "setup_s": round(setup, 3)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("spec", nargs="?", default="specs/paper_case.swarm")
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="10 runs of 5 s")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" /
                                             "campaign_throughput.json"))
    args = parser.parse_args()
    if args.quick:
        args.runs, args.duration = 10, 5.0
    checked = pipeline.lint_file(ROOT / args.spec)
    result = pipeline.synthesize(checked)
    assert checked.mission is not None and result.strategy is not None, args.spec
    target = pipeline.campaign_target(checked.mission, result.strategy, args.spec)
    specs = plan([target], [()], args.runs, args.seed, duration=args.duration, dt=0.01)

    load_before = os.getloadavg()
    start = time.perf_counter()
    serial = list(Serial().stream([target], specs))
    serial_wall = time.perf_counter() - start

    start = time.perf_counter()
    with OnDask(workers=args.workers) as cluster:
        started = time.perf_counter()
        workers = cluster.workers
        dask = list(cluster.stream([target], specs))
        dask_wall = time.perf_counter() - started
    setup = started - start
    same = _strip(serial) == _strip(dask)

    rows = [_row("one process (Serial)", 1, serial, serial_wall, 0.0),
            _row("Dask LocalCluster", workers, dask, dask_wall, setup)]
    print(f"campaign throughput: {args.runs} runs of {args.duration:g} s of {args.spec}, "
          f"dt = 0.01 s ({platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()})")
    print(f"{'executor':<22} {'workers':>7} {'wall s':>8} {'runs/s':>8} {'runs/s/worker':>14} "
          f"{'s in a run':>11} {'CPU s/run':>10} {'start s':>8}")
    for r in rows:
        print(f"{r['executor']:<22} {r['workers']:>7} {r['wall_s']:>8.2f} {r['runs_per_s']:>8.2f} "
              f"{r['runs_per_s_per_worker']:>14.2f} {r['mean_run_s']:>11.3f} "
              f"{r['mean_run_cpu_s']:>10.3f} {r['setup_s']:>8.2f}")
    speedup = rows[1]["runs_per_s"] / rows[0]["runs_per_s"]
    efficiency = rows[1]["runs_per_s_per_worker"] / rows[0]["runs_per_s_per_worker"]
    cpu = rows[1]["mean_run_cpu_s"] / rows[0]["mean_run_cpu_s"]
    print(f"Dask: {speedup:.2f}x the one-process rate with {workers} workers "
          f"({efficiency:.0%} per worker); CPU per run on a worker / in one process: "
          f"{cpu:.2f}; per-run results identical: {same}; load average "
          f"{load_before[0]:.1f} before, {os.getloadavg()[0]:.1f} after")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"spec": args.spec, "runs": args.runs,
                               "duration_s": args.duration, "rows": rows,
                               "speedup": round(speedup, 3),
                               "per_worker_efficiency": round(efficiency, 3),
                               "cpu_per_run_ratio": round(cpu, 3),
                               "identical_results": same, "load_before": load_before,
                               "load_after": os.getloadavg()},
                              indent=1) + "\n", encoding="utf-8")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
