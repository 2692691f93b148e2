"""`swarmspec monitor RUN_DIR`: re-check a recorded run against its mission."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarmspec import frontend, monitor, record
from swarmspec.cli.common import add_command, add_format
from swarmspec.cli.output import Output, envelope, run_reported


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "monitor", "check a recorded run against its mission", run,
                    "example:\n  swarmspec monitor ~/.cache/swarmspec/runs/paper_case\n"
                    "exit status: 0 the run satisfies the mission, 1 it violates it, 2 the "
                    "run or the mission cannot be read, or the mission is not the run's, 3 "
                    "inconclusive: nothing failed, but the run ended waiting for a liveness "
                    "guarantee (docs/simulation.md)\n")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--mission", metavar="FILE", help="default: the run's mission file")
    add_format(p)


def find_mission(run_dir: Path, mission_file: str) -> Path:
    """The run's mission file: as recorded, else relative to the run directory."""
    p = Path(mission_file)
    for candidate in (p, run_dir / p, run_dir / p.name):
        if candidate.is_file():
            return candidate
    return p


@envelope("monitor")
def run(args: argparse.Namespace, out: Output) -> int:
    return check_into(out, Path(args.run_dir), args.mission)


def check_run(run_dir: Path, mission_path: str | Path | None = None, *, fmt: str = "text",
              require_liveness: bool | None = None) -> int:
    """0 satisfied, 1 violated, 2 the run or the mission could not be read, 3 inconclusive."""
    return run_reported(Output("monitor", json=fmt == "json"), lambda out: check_into(
        out, run_dir, mission_path, require_liveness=require_liveness))


def check_into(out: Output, run_dir: Path, mission_path: str | Path | None = None, *,
               require_liveness: bool | None = None) -> int:
    """`check_run`, reporting into `out`."""
    try:
        recorded = record.load(run_dir)
    except (OSError, KeyError, ValueError, json.JSONDecodeError) as exc:
        return out.cannot_run(f"{run_dir}: cannot read the run record ({exc})")
    path = Path(mission_path) if mission_path is not None else find_mission(
        run_dir, recorded.mission_file)
    try:
        result = frontend.load(path)
    except frontend.SourceError as exc:
        return out.refuse_file(str(path), str(exc))
    out.add_file(str(path), "ok" if result.ok else "errors", result.diagnostics)
    if result.mission is None:
        return out.cannot_run(f"{path}: the mission has errors (run `swarmspec lint {path}`)")
    other = monitor.different_mission(result.mission, recorded)
    if other is not None:  # its checks would only report the mismatch, check by check
        return out.cannot_run(f"{run_dir}: {other}")
    report = monitor.check(result.mission, recorded, require_liveness=require_liveness)
    if out.json:
        out.result = {"run": str(run_dir), **monitor.report_json(report)}
    else:
        print(f"monitor {run_dir} against {path}")
        print(monitor.render_table(report))
        sys.stdout.flush()
    return monitor.exit_code(report)
