"""`swarmspec explain` on the synthesis benchmark's N x N missions with the goal walled off.

The missions are benchmarks/synthesis.py's (the paper's shape: three formations, about
15 % random obstacles, the battery input and its assumptions, home and goal at opposite
corners), with the goal's two free neighbours turned into obstacles, so the mission is
unrealizable (reason class "unreachable-walls"). Each row times, in subprocesses, end to
end: `swarmspec check --format json` (the baseline: verdict, guarantee core, and since
issue 13 the reason line) and `swarmspec explain --format json` (reason class, cores,
counter-play), the median of `--repeat` runs, with each child's peak memory.

    python benchmarks/explain.py --sizes 16 32 64 128

Prints a table and writes benchmarks/results/explain.json. The issue's target: explain on
the 64 x 64 mission in under a minute.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from synthesis import generate, machine, measured, median_run  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "explain.json"


def walled(n: int, seed: int = 0) -> str:
    """The n x n benchmark mission with the goal corner (n-1, n-1) walled off."""
    lines = generate(n, seed).replace(f"mission bench_{n}", f"mission bench_walled_{n}")
    rows = lines.split("\n")
    top = rows.index("map") + 1  # the first map row is r = n - 1
    for r, c in ((n - 1, n - 2), (n - 2, n - 1)):
        glyphs = rows[top + (n - 1 - r)].split()
        glyphs[c] = "#"
        rows[top + (n - 1 - r)] = "  " + " ".join(glyphs)
    return "\n".join(rows)


def timed(command: str, path: Path, timeout: float, repeat: int) -> dict[str, Any]:
    exe = Path(sys.executable).with_name("swarmspec")

    def once() -> dict[str, Any]:
        run = measured([str(exe), command, str(path), "--format", "json"], timeout)
        doc = json.loads(run["stdout"]) if run["stdout"] else {}
        result = doc.get("result") or {}
        reason = result.get("reason") or {}
        play = result.get("counter_play") or {}
        return {"seconds": run["seconds"], "cpu_seconds": run["cpu_seconds"],
                "memory_mb": run["memory_mb"], "exit_code": doc.get("exit_code"),
                "class": reason.get("class"), "steps": len(play.get("steps", []))}

    return median_run(once, repeat)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[16, 32, 64])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=600)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--output", type=Path, default=RESULTS)
    args = ap.parse_args()
    started = machine()
    rows = []
    print(f"{'N':>5} | {'check s (cpu)':>14} | {'explain s (cpu)':>16} | {'MB':>6} | class")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            path = Path(tmp) / f"bench_walled_{n}.swarm"
            path.write_text(walled(n, args.seed), "utf-8")
            check = timed("check", path, args.timeout, args.repeat)
            explain = timed("explain", path, args.timeout, args.repeat)
            rows.append({"n": n, "check": check, "explain": explain})
            print(f"{n:>5} | {check['seconds']:>7.2f} ({check['cpu_seconds']:.2f}) | "
                  f"{explain['seconds']:>8.2f} ({explain['cpu_seconds']:.2f}) | "
                  f"{explain['memory_mb']:>6} | {explain['class']}", flush=True)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({
        "machine": started, "machine_at_end": machine(), "seed": args.seed,
        "command": sys.argv[1:], "rows": rows}, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
