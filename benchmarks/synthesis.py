"""Synthesis benchmark: swarmspec against slugs and TuLiP, side by side in one run.

Grid rows: N x N missions in the shape of the paper's case study (three
formations, about 15 % random obstacles, one `battery` input with the
paper's assumptions, home and goal at opposite corners, connected).
swarmspec is timed as `swarmspec check FILE --format json` in a subprocess,
end to end (process start, front end, DFTS, QP feasibility, BDD game,
fixpoint, strategy); its peak memory is the child's maximum resident set.
Twice: cold (a fresh SWARMSPEC_HOME, so the store of QP feasibility answers is
empty and every move is simulated) and warm (the same check again, answered
from the store the mission's first check filled: the edit-check loop, and every
`compile`, `simulate` or `demo` after a `check`). Both run with bytecode
compiled, as an installed package has it (`installed`).

slugs (C++, CUDD; `--slugs PATH`, not a dependency: docs/performance.md says
how to build it) is timed as its own process, from start to explicit
strategy (`--sysInitRoboticsSemantics --explicitStrategy`), on the same game:
`baselines/slugs_input.py` writes swarmspec's BDDs of the QP-pruned DFTS
into slugs' input format (that conversion is done here, untimed). TuLiP 1.4
runs in a subprocess on the same mission (recursion limit raised), strategy
included, at `--tulip-sizes`.

Input rows: the paper's map with ten bool inputs used in assumptions and
guarantees (specs/paper_signals.swarm), a 64 x 64 map with a 4-valued enum
used in both, and the issue's cases of inputs nothing reads (64 x 64 with a
4-valued enum, a 12-cell map with 9 and 10 bool inputs): swarmspec's time,
memory and compiled module size, and the verdicts of the explicit engine
(where it fits in memory) and of TuLiP (realizability only, where it runs in
seconds) next to swarmspec's.

    python benchmarks/synthesis.py --sizes 16 32 64 128 256 --tulip-sizes 16 \\
        --slugs /work/ext/slugs/src/slugs
    python benchmarks/synthesis.py --sizes 512 1024 --repeat 1 --no-inputs --tulip-sizes \\
        --output benchmarks/results/synthesis_large.json   # the big rows

Prints tables and writes benchmarks/results/synthesis.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import subprocess
import sys
import tempfile
import time
from collections import deque
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results" / "synthesis.json"
sys.path.insert(0, str(ROOT / "benchmarks"))

SWARM = """swarm
  robots 3
  radius 0.05
  separation 0.3
  max_speed 5.0
end
formation horizon  = (-0.35, 0) (0, 0) (0.35, 0)
formation vertical = (0, -0.35) (0, 0) (0, 0.35)
formation triangle = (0, 0.3) (-0.26, -0.15) (0.26, -0.15)
"""


def _connected(free: list[list[bool]], n: int) -> bool:
    seen = {(0, 0)}
    queue = deque([(0, 0)])
    while queue:
        c, r = queue.popleft()
        for dc, dr in ((1, 0), (0, 1), (-1, 0), (0, -1)):
            nc, nr = c + dc, r + dr
            if 0 <= nc < n and 0 <= nr < n and free[nc][nr] and (nc, nr) not in seen:
                seen.add((nc, nr))
                queue.append((nc, nr))
    return (n - 1, n - 1) in seen


def grid_map(n: int, seed: int = 0, density: float = 0.15) -> str:
    """The map block of an n x n benchmark mission (deterministic in `seed`)."""
    rng = random.Random(seed * 1000003 + n)
    while True:
        free = [[rng.random() >= density for _ in range(n)] for _ in range(n)]
        for c, r in ((0, 0), (1, 0), (0, 1), (n - 1, n - 1), (n - 2, n - 1), (n - 1, n - 2)):
            if 0 <= c < n and 0 <= r < n:
                free[c][r] = True
        if _connected(free, n):
            break
    rows = []
    for r in reversed(range(n)):
        glyphs = []
        for c in range(n):
            if (c, r) == (0, 0):
                glyphs.append("H")
            elif (c, r) == (n - 1, n - 1):
                glyphs.append("G")
            else:
                glyphs.append("." if free[c][r] else "#")
        rows.append("  " + " ".join(glyphs))
    return "map\n" + "\n".join(rows) + "\nend\nlegend\n  H = home\n  G = goal\nend\n"


def generate(n: int, seed: int = 0, density: float = 0.15) -> str:
    """The .swarm text of an n x n benchmark mission (deterministic in `seed`)."""
    return f"""mission bench_{n}
workspace {n} x {n} cell 1.0
{grid_map(n, seed, density)}{SWARM}input battery : bool = true
start home vertical
assume always (!battery & home -> next battery)
assume always (!battery & !home -> next !battery)
guarantee always eventually (goal & triangle)
guarantee always eventually battery
"""


def generate_enum(n: int, seed: int = 0) -> str:
    """An n x n mission with a 4-valued enum next to the paper's battery: an operating mode
    the environment switches (alert never straight back to idle, idle now and then); the
    swarm stays off the goal after an alert and comes home whenever the mode is charge."""
    return f"""mission bench_enum_{n}
workspace {n} x {n} cell 1.0
{grid_map(n, seed)}{SWARM}input battery : bool = true
input mode : {{idle, patrol, charge, alert}} = idle
start home vertical
assume always (!battery & home -> next battery)
assume always (!battery & !home -> next !battery)
assume always (mode == alert -> next mode != idle)
assume always eventually mode == idle
guarantee always (mode == alert -> next !goal)
guarantee always eventually (goal & triangle)
guarantee always eventually battery
guarantee always eventually (mode != charge | home)
"""


def small_mission(k: int) -> str:
    """The issue's small case: a 12-cell map (4 x 3) with the paper's battery and k more
    bool inputs that nothing reads (k + 1 inputs in all)."""
    extra = "".join(f"input s{i} : bool\n" for i in range(1, k + 1))
    return f"""mission small_{k + 1}
workspace 4 x 3 cell 1.0
map
  . . . G
  . # . .
  H . . .
end
legend
  H = home
  G = goal
end
{SWARM}input battery : bool = true
{extra}start home vertical
assume always (!battery & home -> next battery)
assume always (!battery & !home -> next !battery)
guarantee always eventually (goal & triangle)
guarantee always eventually battery
"""


SIGNALS = ROOT / "specs" / "paper_signals.swarm"
"""The paper's map with ten bool inputs (a door on the shaft, wind, three alarms, a beacon,
three inspection requests and the battery), in assumptions and guarantees."""


# --- running and measuring a process ---------------------------------------------------

LAUNCHER = """import os, sys, time
t0 = time.perf_counter()
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[1], sys.argv[1:])
_, status, usage = os.wait4(pid, 0)
cpu = usage.ru_utime + usage.ru_stime
sys.stderr.write(f"\\n@@measured {time.perf_counter() - t0} {cpu} {usage.ru_maxrss}\\n")
sys.exit(os.waitstatus_to_exitcode(status))
"""
"""Runs a command from a small process (python -S) and reports its wall time, CPU time and
peak memory: a child forked from this (large) process would count its pages too."""


ENV: dict[str, str] = {}
"""Set by `main` for every timed process: the bytecode cache and swarmspec's home."""


def measured(cmd: list[str], timeout: float, cwd: Path | None = None,
             env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run `cmd`; wall and CPU seconds, peak resident memory (MiB) and its output. On a
    shared machine the CPU time (user + system) varies much less than the wall time."""
    import shutil

    exe = shutil.which(cmd[0]) or cmd[0]
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen([sys.executable, "-S", "-c", LAUNCHER, exe, *cmd[1:]],
                                stdout=out, stderr=err, cwd=cwd,
                                env={**os.environ, **ENV, **(env or {})})
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return {"seconds": timeout, "cpu_seconds": None, "timeout": True,
                    "returncode": None, "memory_mb": None, "stdout": "", "stderr": ""}
        out.seek(0)
        err.seek(0)
        stderr, _, tail = err.read().rpartition("\n@@measured ")
        seconds, cpu, maxrss = tail.split()
        return {"seconds": round(float(seconds), 3), "cpu_seconds": round(float(cpu), 3),
                "memory_mb": round(int(maxrss) / 1024, 1), "returncode": proc.returncode,
                "timeout": False, "stdout": out.read(), "stderr": stderr}


def median_run(run: Any, repeat: int) -> dict[str, Any]:
    """`run()` `repeat` times; the result with the median time, plus every time."""
    runs = sorted((run() for _ in range(max(1, repeat))), key=lambda r: float(r["seconds"]))
    chosen = dict(runs[len(runs) // 2])
    chosen["all_seconds"] = [r["seconds"] for r in runs]
    return chosen


def time_swarmspec(path: Path, timeout: float, home: Path | None = None) -> dict[str, Any]:
    """`swarmspec check` on `path`, with `home` as SWARMSPEC_HOME (its store of feasibility
    answers: a fresh folder is a cold store, one a check of this mission filled is warm)."""
    exe = Path(sys.executable).with_name("swarmspec")
    home = home or Path(tempfile.mkdtemp(dir=ENV.get("SWARMSPEC_HOME")))
    run = measured([str(exe), "check", str(path), "--format", "json"], timeout,
                   env={"SWARMSPEC_HOME": str(home)})
    if run["timeout"]:
        return {"status": "timeout", "seconds": timeout}
    try:
        report = json.loads([ln for ln in run["stdout"].splitlines() if '"realizable"' in ln][-1])
        report = report.get("result") or report  # the JSON envelope of every command
        report["realizable"]
    except (json.JSONDecodeError, IndexError, KeyError, AttributeError):
        return {"status": "error", "seconds": run["seconds"], "stderr": run["stderr"][-2000:]}
    return {"status": "ok", "seconds": run["seconds"], "cpu_seconds": run["cpu_seconds"],
            "memory_mb": run["memory_mb"],
            "realizable": report["realizable"], "states": report["dfts"]["states"],
            "edges": report["dfts"]["edges"], "strategy_nodes": report["strategy_nodes"],
            "stages": report["timings"], "cross_check": report["cross_check"]}


def slugs_input(path: Path, out: Path) -> dict[str, Any]:
    """Write the mission's game (its QP-pruned DFTS) in slugs' format; untimed setup."""
    from baselines.slugs_input import slugsin

    from swarmspec import pipeline
    from swarmspec.abstraction import feasibility

    t0 = time.perf_counter()
    checked = pipeline.lint_file(path)
    assert checked.mission is not None, path
    dfts = feasibility.abstract(checked.mission, checked.dfts).dfts
    out.write_text(slugsin(checked.mission, dfts))
    return {"seconds": round(time.perf_counter() - t0, 3), "bytes": out.stat().st_size}


def time_slugs(slugs: Path, game: Path, timeout: float) -> dict[str, Any]:
    strategy = game.with_suffix(".strategy")
    run = measured([str(slugs), "--sysInitRoboticsSemantics", "--explicitStrategy",
                    str(game), str(strategy)], timeout)
    if run["timeout"]:
        return {"status": "timeout", "seconds": timeout}
    verdict = None
    if "Specification is realizable" in run["stderr"]:
        verdict = True
    elif "Specification is unrealizable" in run["stderr"]:
        verdict = False
    if verdict is None:
        return {"status": "error", "seconds": run["seconds"], "stderr": run["stderr"][-1000:]}
    states = 0
    if strategy.exists():
        with strategy.open() as fh:
            states = sum(1 for line in fh if line.startswith("State "))
        strategy.unlink()
    return {"status": "ok", "seconds": run["seconds"], "cpu_seconds": run["cpu_seconds"],
            "memory_mb": run["memory_mb"], "realizable": verdict, "strategy_states": states}


TULIP_RUNNER = """
import sys, time, json
sys.setrecursionlimit(1000000)
import threading
threading.stack_size(512 * 1024 * 1024)
result = {}
def run():
    from swarmspec.frontend import load
    from swarmspec.synthesis import tulip_backend
    t0 = time.perf_counter()
    mission = load(sys.argv[1]).mission
    out = tulip_backend.synthesize(mission, strategy=sys.argv[2] == "strategy")
    result.update(realizable=out.realizable, seconds=time.perf_counter() - t0,
                  strategy_nodes=out.strategy_nodes)
t = threading.Thread(target=run)
t.start(); t.join()
print(json.dumps(result))
"""


def time_tulip(path: Path, timeout: float, strategy: bool = True) -> dict[str, Any]:
    run = measured([sys.executable, "-c", TULIP_RUNNER, str(path),
                    "strategy" if strategy else "realizability"], timeout, cwd=ROOT)
    if run["timeout"]:
        return {"status": "timeout", "seconds": timeout}
    lines = [ln for ln in run["stdout"].splitlines() if ln.startswith("{")]
    if run["returncode"] != 0 or not lines:
        return {"status": "error", "seconds": run["seconds"], "stderr": run["stderr"][-1000:]}
    out = json.loads(lines[-1])
    return {"status": "ok", "seconds": run["seconds"], "cpu_seconds": run["cpu_seconds"],
            "memory_mb": run["memory_mb"],
            "realizable": out["realizable"], "strategy_nodes": out["strategy_nodes"]}


def time_explicit(path: Path, timeout: float) -> dict[str, Any]:
    """The explicit engine alone (`--backend explicit`) for its verdict."""
    exe = Path(sys.executable).with_name("swarmspec")
    run = measured([str(exe), "check", str(path), "--format", "json", "--backend", "explicit"],
                   timeout)
    if run["timeout"]:
        return {"status": "timeout", "seconds": timeout}
    lines = [ln for ln in run["stdout"].splitlines() if '"realizable"' in ln]
    if "cannot run" in run["stderr"]:
        return {"status": "refused", "seconds": run["seconds"], "why": run["stderr"].strip()}
    if not lines:
        return {"status": "error", "seconds": run["seconds"], "stderr": run["stderr"][-1000:]}
    report = json.loads(lines[-1])
    report = report.get("result") or report
    return {"status": "ok", "seconds": run["seconds"], "memory_mb": run["memory_mb"],
            "realizable": report["realizable"]}


def module_size(path: Path, tmp: Path) -> int | None:
    exe = Path(sys.executable).with_name("swarmspec")
    out = tmp / (path.stem + "_module.py")
    run = measured([str(exe), "compile", str(path), "-o", str(out)], 1200)
    return out.stat().st_size if run["returncode"] == 0 and out.exists() else None


# --- the tables --------------------------------------------------------------------------

def _s(row: dict[str, Any] | None) -> str:
    """Wall seconds (CPU seconds) of a timed run, or its status."""
    if not row:
        return "-"
    if row.get("status") != "ok":
        return str(row.get("status"))
    return f"{row['seconds']} ({row.get('cpu_seconds')})"


def _ratio(a: dict[str, Any] | None, b: dict[str, Any] | None) -> str:
    """How many times longer a took than b: wall (CPU)."""
    if not a or not b or a.get("status") != "ok" or b.get("status") != "ok":
        return "-"
    wall = float(a["seconds"]) / float(b["seconds"])
    cpu = float(a["cpu_seconds"]) / float(b["cpu_seconds"])
    return f"{wall:.1f}x ({cpu:.1f}x)"


GAME_STAGES = ("bdd game", "fixpoint", "strategy")
"""The stages of `check` that do what slugs does with its input: from the game (the
QP-pruned DFTS and the clauses) to a strategy."""


def game_to_strategy(run: dict[str, Any]) -> float | None:
    """Seconds swarmspec's `check` spent from the game to the strategy (its `--format json`
    stage times), the work slugs does; None when a stage is missing."""
    stages = run.get("stages") or {}
    if run.get("status") != "ok" or any(k not in stages for k in GAME_STAGES):
        return None
    return round(sum(float(stages[k]) for k in GAME_STAGES), 4)


def _game_ratio(slugs: dict[str, Any] | None, swarmspec: dict[str, Any]) -> str:
    """How many times longer slugs (its process, start to strategy) took than swarmspec's
    game-to-strategy stages."""
    game = game_to_strategy(swarmspec)
    if not slugs or slugs.get("status") != "ok" or not game:
        return "-"
    return f"{float(slugs['seconds']) / game:.1f}x"


def grid_rows(args: argparse.Namespace, tmp: Path) -> list[dict[str, Any]]:
    rows = []
    print("wall seconds (CPU seconds in parentheses); ratios > 1: swarmspec is faster; "
          "'cold': a first check, the store of QP feasibility answers empty; 'warm': the "
          "same check again, answered from the store its first run filled; 'game to "
          "strategy': swarmspec's bdd game + fixpoint + strategy stages, the work slugs "
          "does (end to end adds Python start-up, the front end, the DFTS and the QP "
          "feasibility stage, which slugs does not do)", flush=True)
    print("| N x N x 3 | states | end to end, cold [s] | end to end, warm [s] "
          "| qp feasibility cold / warm [s] | game to strategy [s] | fixpoint [s] "
          "| memory [MB] | nodes | slugs [s] | slugs memory [MB] "
          "| slugs / swarmspec cold | slugs / swarmspec warm "
          "| slugs / swarmspec game to strategy | TuLiP [s] "
          "| TuLiP / swarmspec cold | TuLiP / swarmspec warm | verdicts |", flush=True)
    print("|---" * 18 + "|", flush=True)
    for n in args.sizes:
        path = tmp / f"bench_{n}.swarm"
        path.write_text(generate(n, args.seed))
        repeat = args.repeat if n <= 128 else 1
        warm = Path(tempfile.mkdtemp(dir=tmp))
        row: dict[str, Any] = {"n": n, "swarmspec": median_run(
            lambda p=path: time_swarmspec(p, args.timeout), repeat)}
        time_swarmspec(path, args.timeout, warm)  # fills the store, untimed
        row["swarmspec_warm"] = median_run(
            lambda p=path, h=warm: time_swarmspec(p, args.timeout, h), repeat)
        if args.slugs and n in args.slugs_sizes:
            game = tmp / f"bench_{n}.slugsin"
            row["slugs_input"] = slugs_input(path, game)
            row["slugs"] = median_run(
                lambda g=game: time_slugs(args.slugs, g, args.timeout), repeat)
            game.unlink()
        if n in args.tulip_sizes:
            row["tulip"] = time_tulip(path, args.tulip_timeout)
        rows.append(row)
        s, w = row["swarmspec"], row["swarmspec_warm"]
        sl, tu = row.get("slugs"), row.get("tulip")
        verdicts = "/".join(str(r.get("realizable"))[0] for r in (s, w, sl, tu) if r)
        stages, warm_stages = s.get("stages", {}), w.get("stages", {})
        game = game_to_strategy(s)
        s["game_to_strategy_seconds"] = game
        print(f"| {n} | {s.get('states', '-')} | {_s(s)} | {_s(w)} "
              f"| {stages.get('qp feasibility', '-')} / {warm_stages.get('qp feasibility', '-')} "
              f"| {'-' if game is None else game} | {stages.get('fixpoint', '-')} "
              f"| {s.get('memory_mb', '-')} | {s.get('strategy_nodes', '-')} | {_s(sl)} "
              f"| {(sl or {}).get('memory_mb', '-')} | {_ratio(sl, s)} | {_ratio(sl, w)} "
              f"| {_game_ratio(sl, s)} | {_s(tu)} | {_ratio(tu, s)} | {_ratio(tu, w)} "
              f"| {verdicts} |", flush=True)
    return rows


def _verdict(r: dict[str, Any]) -> str:
    if r.get("status") in ("not run", "refused"):
        return str(r["status"])
    if r.get("status") != "ok":
        return f"{r.get('status')} after {r.get('seconds')} s"
    return f"{'realizable' if r['realizable'] else 'unrealizable'} in {r['seconds']} s"


def input_rows(args: argparse.Namespace, tmp: Path) -> list[dict[str, Any]]:
    unused_enum = generate(64, args.seed).replace(
        "input battery : bool = true\n", "input battery : bool = true\n"
        "input mode : {a, b, c, d}\n").replace("bench_64", "bench_64_unused_enum")
    # (title, file stem, text, run the explicit engine, run TuLiP)
    cases = [("paper map, 10 bool inputs", "paper_signals", SIGNALS.read_text(), True, True),
             ("64 x 64, 4-valued enum", "bench_enum_64", generate_enum(64, args.seed),
              True, False),
             ("64 x 64, unused 4-valued enum", "bench_64_unused_enum", unused_enum, True,
              False),
             ("12-cell map, 9 bool inputs", "small_9", small_mission(8), False, True),
             ("12-cell map, 10 bool inputs", "small_10", small_mission(9), False, True)]
    rows = []
    print("\n| mission | states | swarmspec [s] | memory [MB] | verdict | nodes "
          "| module [KiB] | cross-check | explicit engine | TuLiP (realizability) |",
          flush=True)
    print("|---|---|---|---|---|---|---|---|---|---|", flush=True)
    for title, stem, text, explicit, tulip in cases:
        path = tmp / f"{stem}.swarm"
        path.write_text(text)
        row: dict[str, Any] = {"mission": title, "swarmspec": time_swarmspec(path, args.timeout)}
        size = module_size(path, tmp)
        row["module_bytes"] = size
        # the explicit engine needs gigabytes above a few million states x valuations^2
        row["explicit"] = (time_explicit(path, args.explicit_timeout) if explicit
                           else {"status": "not run"})
        row["tulip"] = (time_tulip(path, args.tulip_timeout, strategy=False) if tulip
                        else {"status": "not run"})
        rows.append(row)
        s = row["swarmspec"]
        check = str(s.get("cross_check", "-")).split(":")[0]
        print(f"| {title} | {s.get('states', '-')} | {_s(s)} | {s.get('memory_mb', '-')} "
              f"| {_verdict(s).split(' in ')[0]} | {s.get('strategy_nodes', '-')} "
              f"| {'-' if size is None else round(size / 1024, 1)} | {check} "
              f"| {_verdict(row['explicit'])} | {_verdict(row['tulip'])} |", flush=True)
    return rows


def installed(tmp: Path) -> None:
    """Time swarmspec as installed: with its bytecode compiled, as pip compiles it (this
    checkout is an editable install, and the environment may say not to write bytecode,
    which would compile every module from source in every timed run). The bytecode goes
    to a temporary folder, never into the source tree; one untimed check writes it."""
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    ENV["PYTHONPYCACHEPREFIX"] = str(tmp / "bytecode")
    ENV["SWARMSPEC_HOME"] = str(tmp / "homes")
    Path(ENV["SWARMSPEC_HOME"]).mkdir()
    exe = Path(sys.executable).with_name("swarmspec")
    measured([str(exe), "check", str(SIGNALS), "--format", "json"], 600,
             env={"SWARMSPEC_FEASIBILITY_STORE": "off"})


def machine() -> dict[str, Any]:
    return {"python": platform.python_version(), "platform": platform.platform(),
            "cpus": os.cpu_count(), "load_average": [round(x, 2) for x in os.getloadavg()]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[16, 32, 64, 128, 256])
    ap.add_argument("--tulip-sizes", type=int, nargs="*", default=[16])
    ap.add_argument("--slugs", type=Path, help="a slugs binary (optional)")
    ap.add_argument("--slugs-sizes", type=int, nargs="*", default=[16, 32, 64, 128, 256, 512])
    ap.add_argument("--timeout", type=float, default=1200)
    ap.add_argument("--tulip-timeout", type=float, default=600)
    ap.add_argument("--explicit-timeout", type=float, default=600)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs per size up to 128 (the median is reported); TuLiP runs once")
    ap.add_argument("--no-inputs", action="store_true", help="skip the input rows")
    ap.add_argument("--output", type=Path, default=RESULTS)
    args = ap.parse_args()
    started = machine()
    with tempfile.TemporaryDirectory() as tmp:
        installed(Path(tmp))
        rows = grid_rows(args, Path(tmp))
        inputs = [] if args.no_inputs else input_rows(args, Path(tmp))
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({
        "machine": started, "machine_at_end": machine(), "seed": args.seed,
        "command": sys.argv[1:], "rows": rows, "input_rows": inputs},
        indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
