"""`swarmspec demo-waypoint`: the paper's Fig. 3, one waypoint reached in fixed time."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmspec import locations
from swarmspec.cli.common import EXIT_CANNOT_RUN, EXIT_OK, add_command, error, unwritable


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "demo-waypoint", "reproduce the paper's Fig. 3 (one waypoint reached in "
                    "fixed time past an obstacle)", run)
    p.add_argument("--out", metavar="DIR",
                   help="where to write waypoint.png (default: the user's runs folder)")


def run(args: argparse.Namespace) -> int:
    from swarmspec.viz.paper_figures import fig3_report, fig3_trajectory, plot_fig3

    out = Path(args.out) if args.out else locations.runs_dir()
    problem = unwritable(out, "--out" if args.out else None, "--out DIR")
    if problem is not None:
        error(problem)
        return EXIT_CANNOT_RUN
    run_ = fig3_trajectory()
    try:
        path = plot_fig3(out / "waypoint.png", run_)
    except OSError as exc:
        error(f"cannot write {out / 'waypoint.png'}: {exc.strerror or exc}; a waypoint.png "
              "that was there is unchanged (free some space, or choose another --out)")
        return EXIT_CANNOT_RUN
    print(f"wrote {path} (the paper's Fig. 3: one waypoint past an obstacle within T_ud)")
    print(fig3_report(run_))
    return EXIT_OK
