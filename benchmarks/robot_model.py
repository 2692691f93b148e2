"""Robot-model campaigns (issue 23): is the paper case safe inside its declared robot model,
and how often does it fail outside it?

Each study is one `swarmspec campaign` (docs/campaign.md), run as a user runs it, on the
paper case with a robot model declared:

  * inside the declared model, where the promise is 0 separation and obstacle violations:
    `position_noise 0.01` declared (specs/paper_case.swarm plus that line, written into the
    work folder) under `noise_disc` up to 0.01 on the ideal plant; and
    specs/paper_case_crazyflie.swarm (velocity_lag 0.2, max_accel 7, position_noise 0) on
    `--plant crazyflie`, with nothing perturbed but the seeds of the random environment
    (any noise is outside its position_noise 0), and on `--plant lag` at its own 0.2 s;
  * outside it, for the failure-rate table: the same noise mission under noise_disc 0.02 and
    0.05, the Crazyflie mission on `--plant lag` at 0.3 and 0.4 s and on `--plant crazyflie`
    under noise_disc 0.002, and the ideal-model specs/paper_case.swarm on `--plant lag` at
    0.2 s.

    python benchmarks/robot_model.py                      # every study, 2 workers (~40 min)
    python benchmarks/robot_model.py --only noise_inside  # one study
    python benchmarks/robot_model.py --quick              # 4 runs of each, a smoke test
    python benchmarks/robot_model.py --work DIR --json benchmarks/results/robot_model_campaigns.json

Campaigns go to --work (default: a temporary folder); given a --work that already holds a
study's campaign, it is resumed (`--resume`), so a stopped run continues. Prints one row per
study and perturbation point: runs, clean runs, violations of what the barriers promise
(separation, obstacles, boundary), failing runs by monitor check, the min separation over
the runs (min, 1st and 5th percentile, median), and the command of every unsafe run. Writes
nothing into the source tree unless given --json.
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from swarmspec.campaign.summary import BARRIER_CHECKS, reproduce  # noqa: E402

NOISE_MISSION = "paper_case_noise.swarm"
"""specs/paper_case.swarm with `position_noise 0.01` declared, written into the work folder."""
NOISE_LINE = "  position_noise 0.01  # [m]: the bound robot_model.py's noise studies test\n"


@dataclass(frozen=True)
class Study:
    """One campaign: a mission, its runs and what perturbs them."""

    name: str
    inside: bool
    """Whether every perturbation stays inside the mission's declared robot model."""
    mission: str
    """A path from the repository root, or NOISE_MISSION (in the work folder)."""
    runs: int
    duration: float
    options: tuple[str, ...] = ()
    """`--perturb` and `--plant` options."""


STUDIES = (
    Study("noise_inside", True, NOISE_MISSION, 500, 20.0,
          ("--perturb", "noise_disc=0.005,0.01")),
    Study("crazyflie_inside", True, "specs/paper_case_crazyflie.swarm", 200, 20.0,
          ("--plant", "crazyflie")),
    Study("crazyflie_lag_declared", True, "specs/paper_case_crazyflie.swarm", 60, 20.0,
          ("--plant", "lag")),
    Study("noise_outside", False, NOISE_MISSION, 60, 20.0,
          ("--perturb", "noise_disc=0.02,0.05")),
    Study("crazyflie_lag_0.3", False, "specs/paper_case_crazyflie.swarm", 60, 20.0,
          ("--plant", "lag", "--lag", "0.3")),
    Study("crazyflie_lag_0.4", False, "specs/paper_case_crazyflie.swarm", 60, 20.0,
          ("--plant", "lag", "--lag", "0.4")),
    Study("ideal_model_on_lag_0.2", False, "specs/paper_case.swarm", 60, 20.0,
          ("--plant", "lag", "--lag", "0.2")),
    Study("crazyflie_noise_0.002", False, "specs/paper_case_crazyflie.swarm", 40, 20.0,
          ("--plant", "crazyflie", "--perturb", "noise_disc=0.002")),
)


def write_noise_mission(work: Path) -> Path:
    """The paper case with `position_noise 0.01` declared (after its max_speed line)."""
    text = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
    lines = text.splitlines(keepends=True)
    at = next(k for k, line in enumerate(lines) if line.strip().startswith("max_speed"))
    lines.insert(at + 1, NOISE_LINE)
    path = work / NOISE_MISSION
    path.write_text("".join(lines).replace("mission paper_case\n",
                                           "mission paper_case_noise\n"), "utf-8")
    return path


def command(study: Study, mission: str, out: Path, runs: int, workers: int) -> list[str]:
    """The `swarmspec campaign` words of a study (its program named `swarmspec`)."""
    return ["swarmspec", "campaign", mission, "--runs", str(runs), "--seed", "0",
            "--duration", f"{study.duration:g}", "--dt", "0.01", *study.options,
            "--workers", str(workers), "--out", str(out), "--no-figures"]


def plant(study: Study) -> str:
    """The plant a study flies on, in words: `ideal`, `crazyflie`, `lag 0.3 s`."""
    options = dict(zip(study.options[::2], study.options[1::2], strict=True))
    name = options.get("--plant", "ideal")
    if name != "lag":
        return name
    return f"lag {options['--lag']} s" if "--lag" in options else "lag (velocity_lag)"


def run_study(study: Study, work: Path, runs: int, workers: int) -> dict[str, Any]:
    mission = str(work / NOISE_MISSION) if study.mission == NOISE_MISSION else study.mission
    out = work / study.name
    words = command(study, mission, out, runs, workers)
    print(f"\n== {study.name}: {shlex.join(words)}", flush=True)
    program = Path(sys.executable).with_name("swarmspec")  # this venv's, if there is one
    argv = [str(program) if program.exists() else "swarmspec", *words[1:]]
    if (out / "runs.jsonl").exists():
        argv.append("--resume")  # a campaign already in --out is continued, not rerun
    start = time.perf_counter()
    # cwd: the repository, so the summary's commands name specs/... as a user types them
    done = subprocess.run(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, check=False)
    wall = time.perf_counter() - start
    if done.returncode not in (0, 1):  # 1: some run failed its monitor, which is data
        raise SystemExit(f"{study.name}: the campaign exited {done.returncode}:\n"
                         f"{done.stdout[-3000:]}")
    print("\n".join(ln for ln in done.stdout.splitlines() if " run(s) on " in ln), flush=True)
    header, lines = read_record(out, runs)
    points = sorted({ln["point"] for ln in lines}, key=lambda p: (p != "nominal", p))
    return {"name": study.name, "inside_declared_model": study.inside,
            "mission": study.mission, "runs": runs, "duration_s": study.duration,
            "plant": plant(study), "options": list(study.options),
            "command": shlex.join(words).replace(str(work), "WORK"),
            # this pass's wall time (a resume's is short), and the runs' own, summed over the
            # workers (as long whether the runs were made now or by an earlier pass)
            "pass_wall_s": round(wall, 1),
            "worker_s": round(sum(ln["wall_s"] for ln in lines), 1),
            # what was measured: the controller a change to swarmspec would recompile
            "module_sha256": header["missions"][0]["module_sha256"],
            "points": [point_row([ln for ln in lines if ln["point"] == p]) for p in points]}


def read_record(out: Path, runs: int) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A campaign's header and its lines of runs 0 to `runs` - 1 (a resume with fewer runs
    keeps the others in the record)."""
    header, *lines = [json.loads(text) for text in
                      (out / "runs.jsonl").read_text("utf-8").splitlines() if text]
    return header, [ln for ln in lines if ln["run"] < runs]


def point_row(lines: list[dict[str, Any]]) -> dict[str, Any]:
    """What one perturbation point's runs show."""
    failures: dict[str, int] = {}
    for line in lines:
        for kind in line.get("failures", {}):
            failures[kind] = failures.get(kind, 0) + 1
    unsafe = [ln for ln in lines if set(ln.get("failures", {})) & set(BARRIER_CHECKS)]
    separation = np.array([ln["min_separation"] for ln in lines
                           if ln.get("min_separation") is not None])
    clearance = [ln["min_clearance"] for ln in lines if ln.get("min_clearance") is not None]
    return {
        "point": lines[0]["point"], "runs": len(lines),
        "clean": sum(1 for ln in lines if ln["verdict"] == "pass"),
        "errors": sum(1 for ln in lines if ln["verdict"] == "error"),
        "unsafe": len(unsafe),
        "violations": {k: failures.get(k, 0) for k in BARRIER_CHECKS},
        "failures": dict(sorted(failures.items())),
        "required_separation": lines[0].get("separation"),
        "min_separation": _spread(separation),
        "min_clearance": round(min(clearance), 4) if clearance else None,
        "worst_settle_margin_s": min((ln["settle_margin_s"] for ln in lines
                                      if ln.get("settle_margin_s") is not None),
                                     default=None),
        "qp_failures": sum(int(ln.get("qp_failures", 0)) for ln in lines),
        "unsafe_runs": [{"seed": ln["seed"], "run": ln["run"], "failures": ln["failures"],
                         "min_separation": ln.get("min_separation"),
                         "reproduce": reproduce(ln)} for ln in unsafe],
    }


def _spread(values: np.ndarray) -> dict[str, float] | None:
    """The distribution of a per-run minimum over the runs: its lowest values and median."""
    if not values.size:
        return None
    return {"min": round(float(values.min()), 4),
            "p1": round(float(np.percentile(values, 1)), 4),
            "p5": round(float(np.percentile(values, 5)), 4),
            "median": round(float(np.median(values)), 4),
            "max": round(float(values.max()), 4)}


def print_table(studies: list[dict[str, Any]]) -> None:
    print("\n| study | declared model | plant | perturbation | runs | violations: separation /"
          " obstacles / boundary | failing runs by check | min separation m: min / p1 / p5 / "
          "median | min clearance m | QP fails |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for study in studies:
        for row in study["points"]:
            print("| " + " | ".join(_cells(study, row)) + " |")
    for study in studies:
        for row in study["points"]:
            for bad in row["unsafe_runs"][:5]:
                print(f"{study['name']} {row['point']}: UNSAFE {bad['failures']}: "
                      f"{bad['reproduce']}")


def _cells(study: dict[str, Any], row: dict[str, Any]) -> list[str]:
    v, spread = row["violations"], row["min_separation"]
    kinds = [f"{k} {n}" for k, n in row["failures"].items()]
    if row["errors"]:
        kinds.append(f"error {row['errors']}")
    return [study["name"], "inside" if study["inside_declared_model"] else "outside",
            study["plant"], row["point"], str(row["runs"]),
            f"{v['separation']} / {v['obstacles']} / {v['boundary']}", ", ".join(kinds) or "-",
            " / ".join(f"{spread[k]:.4f}" for k in ("min", "p1", "p5", "median"))
            if spread else "-", str(row["min_clearance"]), str(row["qp_failures"])]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", nargs="+", choices=[s.name for s in STUDIES],
                        help="run these studies only")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="4 runs per study")
    parser.add_argument("--work", type=Path, help="campaign folders (resumed when present)")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args()
    chosen = [s for s in STUDIES if not args.only or s.name in args.only]
    with tempfile.TemporaryDirectory(prefix="swarmspec-robot-model-") as tmp:
        work = (args.work or Path(tmp)).resolve()
        work.mkdir(parents=True, exist_ok=True)
        write_noise_mission(work)
        studies = [run_study(s, work, 4 if args.quick else s.runs, args.workers)
                   for s in chosen]
    print_table(studies)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({
            "benchmark": "robot-model campaigns (issue 23)",
            "machine": f"{platform.machine()}, {platform.system()}, python "
                       f"{platform.python_version()}",
            "noise_mission": f"specs/paper_case.swarm plus `{NOISE_LINE.strip()}` "
                             "in its swarm block",
            "studies": studies}, indent=1, sort_keys=True) + "\n", "utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
