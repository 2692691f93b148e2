"""Where swarmspec writes when the user does not say (`-o`, `--out`).

Everything goes under one per-user folder, never into the working directory (which is
often a source tree): `$SWARMSPEC_HOME` if set, else `$XDG_CACHE_HOME/swarmspec`, else
`~/.cache/swarmspec`. Inside it: `build/` (compiled modules), `runs/` (simulation runs) and
`cache/` (modules compiled for `simulate`, keyed by source and toolchain hash; and
`cache/feasibility/`, the QP feasibility stage's answers, `abstraction/outcomes.py`).
"""

from __future__ import annotations

import os
from pathlib import Path


def home() -> Path:
    """The per-user folder all default outputs go to."""
    explicit = os.environ.get("SWARMSPEC_HOME")
    if explicit:
        return Path(explicit)
    cache = os.environ.get("XDG_CACHE_HOME")
    return (Path(cache) if cache else Path.home() / ".cache") / "swarmspec"


def build_dir() -> Path:
    """Default folder of `swarmspec compile` output."""
    return home() / "build"


def runs_dir() -> Path:
    """Default parent folder of simulation runs."""
    return home() / "runs"


def cache_dir() -> Path:
    """Modules compiled for `simulate` and `campaign`, reused while source and toolchain match."""
    return home() / "cache"
