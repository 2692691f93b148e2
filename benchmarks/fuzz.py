"""Fuzz campaign: hostile inputs through `swarmspec lint`, then `swarmspec check` on those
that lint clean; counts tracebacks, internal errors, time-outs and crashes, and measures the
time and peak memory of every command.

    python benchmarks/fuzz.py                          # 100,000 inputs, 2 workers
    python benchmarks/fuzz.py --inputs 2000 --check-max 100
    python benchmarks/fuzz.py --baseline /tmp/swarmspec-main   # also the listed cases there

Inputs (tests/fuzz_inputs.py, the generators the test suite also uses, seeded here): mutated
specs, specs with edge numbers, deep nesting, random bytes, grammar-built missions with
hostile or sane numbers, and every case issue 12 lists. Each input is written to a file and
the command run on it as a user would (`swarmspec.cli.main`), in a forked child of a
warmed-up process under an address-space limit (--memory-limit) and a time-out; its peak
resident memory comes from wait4 (it includes the ~0.2 GB of imports the child inherits:
the `baseline_rss_mb` row). With --baseline DIR, the listed cases also run on the swarmspec
package in DIR (e.g. `git archive main`), side by side.

Targets (issue 12): 0 tracebacks, 0 internal errors, every lint under 2 s, every check under
30 s or refused with a diagnostic, peak memory under 2 GB. Prints a table and writes
benchmarks/results/fuzz.json; each failing input is kept in benchmarks/results/fuzz-failures/.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import random
import resource
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import fuzz_inputs  # noqa: E402

from swarmspec import formula as fm  # noqa: E402
from swarmspec.cli import main as cli_main  # noqa: E402
from swarmspec.frontend import load_text  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
TARGET_SECONDS = {"lint": 2.0, "check": 30.0}
TARGET_RSS_MB = 2048
TRACEBACK_EXIT = 99
"""Exit status of a child whose command raised: `main` let an exception through."""

MIX = (("mutated", 0.40), ("edge numbers", 0.20), ("grammar", 0.10), ("grammar, sane", 0.10),
       ("random bytes", 0.10), ("deep nesting", 0.10))


def generate(kind: str, rng: random.Random) -> bytes:
    if kind == "random bytes":
        return fuzz_inputs.random_bytes(rng)
    text = {"mutated": fuzz_inputs.mutated_spec, "edge numbers": fuzz_inputs.edge_numbers,
            "deep nesting": fuzz_inputs.deep_nesting,
            "grammar": fuzz_inputs.grammar_mission,
            "grammar, sane": lambda r: fuzz_inputs.grammar_mission(r, sane=True)}[kind](rng)
    return text.encode("utf-8", "surrogatepass")


@dataclass(frozen=True)
class Case:
    """One input, kept in its file only (the campaign's own memory stays flat)."""

    index: int
    kind: str
    path: Path

    @property
    def data(self) -> bytes:
        return self.path.read_bytes()


def cases(count: int, seed: int, folder: Path) -> Iterator[Case]:
    """The issue's listed cases, then `count` generated ones (deterministic in `seed`), each
    written to its file."""
    for k, (name, text) in enumerate(fuzz_inputs.listed_cases().items()):
        path = folder / f"listed{k}.swarm"
        path.write_text(text, encoding="utf-8")
        yield Case(-1 - k, f"listed: {name}", path)
    kinds, weights = zip(*MIX, strict=True)
    master = random.Random(seed)
    for i in range(count):
        kind = master.choices(kinds, weights)[0]
        path = folder / f"case{i}.swarm"
        path.write_bytes(generate(kind, random.Random(seed * 1_000_003 + i)))
        yield Case(i, kind, path)


@dataclass
class Outcome:
    command: str
    case: Case
    exit: int | None
    seconds: float
    rss_mb: float
    problem: str | None
    """traceback, internal error, time-out, crash (a signal), or None."""


def _child(argv: list[str], out: Path, memory: int) -> None:
    """In the forked child: limits, output to `out`, run the command, exit; never returns."""
    code = TRACEBACK_EXIT
    try:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        fd = os.open(out, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        start = time.perf_counter()
        try:
            code = int(cli_main(argv) or 0)
        except SystemExit as exc:
            code = int(exc.code or 0) if not isinstance(exc.code, str) else 2
        except BaseException:  # noqa: BLE001 - exactly what the campaign looks for
            traceback.print_exc()
            code = TRACEBACK_EXIT
        sys.stdout.flush()
        sys.stderr.flush()
        os.write(fd, f"\n@@fuzz {code} {time.perf_counter() - start:.6f}\n".encode())
    finally:
        os._exit(code)


def _classify(text: str, status: int, timed_out: bool) -> tuple[int | None, float, str | None]:
    marker = text.rfind("\n@@fuzz ")
    code, seconds = None, float("nan")
    if marker >= 0:
        _, word, secs = text[marker:].split()
        code, seconds = int(word), float(secs)
        text = text[:marker]
    if timed_out:
        return code, seconds, "time-out"
    if os.WIFSIGNALED(status):
        return code, seconds, f"crash (signal {os.WTERMSIG(status)})"
    if code == TRACEBACK_EXIT or "Traceback (most recent call last)" in text:
        return code, seconds, "traceback"
    if "[E000]" in text or "internal error" in text:
        return code, seconds, "internal error"
    return code, seconds, None


@dataclass
class Pool:
    """At most `workers` forked commands at a time, each with its time-out."""

    workers: int
    memory: int
    folder: Path
    running: dict[int, tuple[str, Case, float, float, Path]] = field(default_factory=dict)
    done: list[Outcome] = field(default_factory=list)

    def submit(self, command: str, case: Case, timeout: float) -> None:
        while len(self.running) >= self.workers:
            self.reap()
        out = self.folder / f"{command}{case.index}.out"
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child([command, str(case.path)], out, self.memory)
        self.running[pid] = (command, case, time.monotonic(), timeout, out)

    def reap(self) -> None:
        """Wait for one command to finish (killing those past their time-out)."""
        while True:
            pid, status, usage = os.wait4(-1, os.WNOHANG)
            if pid:
                break
            now = time.monotonic()
            for other, (_, _, started, timeout, _) in self.running.items():
                if now - started > timeout:
                    os.kill(other, signal.SIGKILL)
                    self.running[other] = (*self.running[other][:3], float("inf"),
                                           self.running[other][4])
            time.sleep(0.001)
        command, case, started, timeout, out = self.running.pop(pid)
        text = out.read_text("utf-8", "replace") if out.exists() else ""
        code, seconds, problem = _classify(text, status, timeout == float("inf"))
        if seconds != seconds:  # no marker: killed; the wall time is the best we have
            seconds = time.monotonic() - started
        self.done.append(Outcome(command, case, code, seconds, usage.ru_maxrss / 1024, problem))
        if problem is None:
            out.unlink(missing_ok=True)

    def drain(self) -> None:
        while self.running:
            self.reap()


def fingerprint(text: str) -> str | None:
    """What the mission is, without comments or positions (same mission, same fingerprint)."""
    mission = load_text(text, "f.swarm").mission
    if mission is None:
        return None
    parts = [mission.grid, sorted((r.name, sorted(r.cells)) for r in mission.regions),
             [(f.name, f.offsets) for f in mission.formations],
             [(i.name, i.domain, i.initial) for i in mission.inputs], mission.params,
             mission.start.cells, mission.start.formation,
             [(r.formations, r.region) for r in mission.only],
             [(c.kind.value, fm.to_text(c.body)) for c in (*mission.assumptions,
                                                           *mission.guarantees)]]
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def to_check(lint: list[Outcome], limit: int, seed: int) -> tuple[list[Case], int]:
    """Distinct missions that linted clean, `limit` of them: every listed one, then the same
    share of each kind of input (round robin, a seeded shuffle within each kind); and how
    many distinct ones there were."""
    distinct: dict[str, Case] = {}
    for o in lint:
        if o.exit == 0 and o.problem is None:
            key = fingerprint(o.case.data.decode("utf-8", "replace"))
            if key is not None:
                distinct.setdefault(key, o.case)
    rng = random.Random(seed)
    by_kind: dict[str, list[Case]] = {}
    for case in distinct.values():
        by_kind.setdefault(case.kind.split(":")[0], []).append(case)
    for group in by_kind.values():
        rng.shuffle(group)
    chosen = by_kind.pop("listed", [])
    queues = [by_kind[k] for k in sorted(by_kind)]
    while len(chosen) < limit and any(queues):
        for queue in queues:
            if queue and len(chosen) < limit:
                chosen.append(queue.pop())
    return chosen, len(distinct)


def _process(argv: list[str], timeout: float, memory: int,
             out: Path) -> tuple[int, float, float, str, bool]:
    """Run `argv` in a fresh process: (status, seconds, peak MB, output, timed out)."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    start = time.monotonic()
    with open(out, "wb") as fh:
        proc = subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, preexec_fn=limit)
    timed_out = False
    while True:  # wait4 rather than Popen.wait: it also gives the child's peak memory
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() - start > timeout and not timed_out:
            proc.kill()
            timed_out = True
        time.sleep(0.01)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return (status, time.monotonic() - start, usage.ru_maxrss / 1024,
            out.read_text("utf-8", "replace"), timed_out)


def baseline(package: Path, listed: list[Case], memory: int,
             timeouts: dict[str, float], folder: Path) -> list[dict[str, Any]]:
    """The listed cases through the swarmspec in `package`, each in a fresh interpreter."""
    script = (f"import sys; sys.path.insert(0, {str(package)!r}); "
              "from swarmspec.cli import main; sys.exit(main(sys.argv[1:]))")
    rows = []
    for case in listed:
        for command in ("lint", "check"):
            status, seconds, rss, text, timed_out = _process(
                [sys.executable, "-c", script, command, str(case.path)], timeouts[command],
                memory, folder / "baseline.out")
            problem = ("time-out" if timed_out else
                       f"crash (signal {os.WTERMSIG(status)})" if os.WIFSIGNALED(status) else
                       "traceback" if "Traceback (most recent call last)" in text else
                       "internal error" if "[E000]" in text else None)
            rows.append({"case": case.kind, "command": command,
                         "exit": os.waitstatus_to_exitcode(status), "seconds": round(seconds, 2),
                         "rss_mb": round(rss), "problem": problem})
    return rows


def summary(outcomes: list[Outcome], command: str) -> dict[str, Any]:
    rows = [o for o in outcomes if o.command == command]
    if not rows:
        return {"cases": 0}
    seconds = sorted(o.seconds for o in rows)
    rss = sorted(o.rss_mb for o in rows)
    problems: dict[str, int] = {}
    for o in rows:
        if o.problem:
            problems[o.problem] = problems.get(o.problem, 0) + 1
    exits: dict[str, int] = {}
    for o in rows:
        exits[str(o.exit)] = exits.get(str(o.exit), 0) + 1
    slow = [o for o in rows if o.seconds > TARGET_SECONDS[command]]
    return {
        "cases": len(rows), "exit_codes": exits, "problems": problems,
        "over_time_target": len(slow), "over_memory_target": sum(
            r > TARGET_RSS_MB for r in rss),
        "seconds": {"median": round(statistics.median(seconds), 4),
                    "p99": round(seconds[int(0.99 * (len(seconds) - 1))], 4),
                    "max": round(seconds[-1], 3)},
        "peak_rss_mb": {"median": round(statistics.median(rss)), "max": round(rss[-1])},
        "slowest": [{"case": o.case.kind, "index": o.case.index, "seconds": round(o.seconds, 2),
                     "exit": o.exit} for o in sorted(rows, key=lambda o: -o.seconds)[:5]],
        "by_kind": {kind: {"cases": len(of), "max_seconds": round(max(o.seconds for o in of), 3),
                           "max_rss_mb": round(max(o.rss_mb for o in of)),
                           "problems": sum(o.problem is not None for o in of)}
                    for kind in sorted({o.case.kind.split(":")[0] for o in rows})
                    for of in [[o for o in rows if o.case.kind.split(":")[0] == kind]]},
    }


def keep_failures(outcomes: list[Outcome], folder: Path) -> list[dict[str, Any]]:
    """Copy each failing input (and the command's output) to `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    kept = []
    for o in outcomes:
        slow = o.seconds > TARGET_SECONDS[o.command] or o.rss_mb > TARGET_RSS_MB
        if o.problem is None and not slow:
            continue
        name = f"{o.command}-{o.case.index}"
        (folder / f"{name}.swarm").write_bytes(o.case.data)
        kept.append({"command": o.command, "case": o.case.kind, "index": o.case.index,
                     "problem": o.problem or "over target", "seconds": round(o.seconds, 2),
                     "rss_mb": round(o.rss_mb), "exit": o.exit, "file": f"{name}.swarm"})
    return kept


def print_table(report: dict[str, Any]) -> None:
    print(f"{'command':<8} {'cases':>7} {'tracebacks':>10} {'internal':>9} {'time-outs':>9} "
          f"{'crashes':>8} {'median s':>9} {'p99 s':>7} {'max s':>7} {'max MB':>7} "
          f"{'>target':>8}")
    for command in ("lint", "check"):
        s = report[command]
        if not s["cases"]:
            continue
        p = s["problems"]
        crashes = sum(v for k, v in p.items() if k.startswith("crash"))
        print(f"{command:<8} {s['cases']:>7} {p.get('traceback', 0):>10} "
              f"{p.get('internal error', 0):>9} {p.get('time-out', 0):>9} {crashes:>8} "
              f"{s['seconds']['median']:>9.3f} {s['seconds']['p99']:>7.2f} "
              f"{s['seconds']['max']:>7.2f} {s['peak_rss_mb']['max']:>7} "
              f"{s['over_time_target'] + s['over_memory_target']:>8}")
    for row in report.get("baseline", []):
        print(f"  baseline {row['command']:<5} {row['case']:<48} exit {row['exit']!s:>4} "
              f"{row['seconds']:>7.2f} s {row['rss_mb']:>6} MB {row['problem'] or ''}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--inputs", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--check-max", type=int, default=2000,
                    help="distinct lint-clean missions to check (listed and grammar first)")
    ap.add_argument("--memory-limit", type=float, default=4.0, help="GB of address space")
    ap.add_argument("--timeout-lint", type=float, default=60.0)
    ap.add_argument("--timeout-check", type=float, default=300.0)
    ap.add_argument("--baseline", type=Path, help="a folder holding another swarmspec package")
    ap.add_argument("--baseline-timeouts", type=float, nargs=2, default=(20.0, 60.0),
                    metavar=("LINT", "CHECK"), help="time-outs there (it may hang)")
    ap.add_argument("--out", type=Path, default=RESULTS / "fuzz.json")
    args = ap.parse_args()
    memory = int(args.memory_limit * 2**30)
    timeouts = {"lint": args.timeout_lint, "check": args.timeout_check}
    os.environ.setdefault("SWARMSPEC_HOME", tempfile.mkdtemp(prefix="swarmspec-fuzz-home-"))
    folder = Path(tempfile.mkdtemp(prefix="swarmspec-fuzz-"))
    cli_main(["lint", str(ROOT / "specs" / "paper_case.swarm")])  # warm up: parser, imports
    import swarmspec.synthesis.bdd_game  # noqa: F401 - imported once, not in every child
    baseline_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    started = time.time()
    pool = Pool(args.workers, memory, folder)
    for k, case in enumerate(cases(args.inputs, args.seed, folder)):
        pool.submit("lint", case, timeouts["lint"])
        if k % 5000 == 0:
            print(f"lint {k:,}/{args.inputs:,} ({time.time() - started:.0f} s)", flush=True)
    pool.drain()
    checked, distinct = to_check(pool.done, args.check_max, args.seed)
    print(f"check: {len(checked):,} of {distinct:,} distinct lint-clean missions", flush=True)
    for k, case in enumerate(checked):
        pool.submit("check", case, timeouts["check"])
        if k % 200 == 0:
            print(f"check {k:,}/{len(checked):,} ({time.time() - started:.0f} s)", flush=True)
    pool.drain()
    clean = sum(o.command == "lint" and o.exit == 0 for o in pool.done)
    report: dict[str, Any] = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "load_average": os.getloadavg()},
        "inputs": sum(o.command == "lint" for o in pool.done), "seed": args.seed,
        "mix": dict(MIX),
        "wall_seconds": round(time.time() - started), "baseline_rss_mb": round(baseline_rss),
        "memory_limit_gb": args.memory_limit, "targets": {
            "seconds": TARGET_SECONDS, "rss_mb": TARGET_RSS_MB},
        "lint_clean": clean, "lint_clean_distinct": distinct, "lint": summary(pool.done, "lint"),
        "check": summary(pool.done, "check"),
        "failures": keep_failures(pool.done, args.out.parent / "fuzz-failures"),
    }
    if args.baseline:
        listed = [o.case for o in pool.done if o.command == "lint" and o.case.index < 0]
        lint_s, check_s = args.baseline_timeouts
        report["baseline"] = baseline(args.baseline, sorted(listed, key=lambda c: -c.index),
                                      memory, {"lint": lint_s, "check": check_s}, folder)
    shutil.rmtree(folder, ignore_errors=True)  # the failing inputs were copied out
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print_table(report)
    bad = sum(len(report[c]["problems"]) for c in ("lint", "check") if report[c]["cases"])
    return 1 if bad or report["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
