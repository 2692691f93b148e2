"""`swarmspec demo-waypoint`: the paper's Fig. 3, one waypoint reached in fixed time."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmspec import locations
from swarmspec.cli.common import EXIT_OK, add_command


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "demo-waypoint", "reproduce the paper's Fig. 3 (one waypoint reached in "
                    "fixed time past an obstacle)", run)
    p.add_argument("--out", metavar="DIR",
                   help="where to write waypoint.png (default: the user's runs folder)")


def run(args: argparse.Namespace) -> int:
    from swarmspec.viz.paper_figures import plot_fig3

    out = Path(args.out) if args.out else locations.runs_dir()
    path = plot_fig3(out / "waypoint.png")
    print(f"wrote {path} (the paper's Fig. 3: one waypoint past an obstacle within T_ud)")
    return EXIT_OK
