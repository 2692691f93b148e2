"""Golden files: compared with the current output, rewritten only when asked
(`pytest --update-goldens`), never created silently by a comparing run."""

from __future__ import annotations

from pathlib import Path

import pytest


def assert_golden(path: Path, actual: str, update: bool, what: str = "output") -> None:
    """`actual` equals the golden at `path`; with `update`, it becomes the golden."""
    if update:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(actual, encoding="utf-8")
    if not path.exists():
        pytest.fail(f"no golden {path.name}: run pytest --update-goldens to create it, "
                    "then review it")
    assert actual == path.read_text("utf-8"), \
        f"{what} changed ({path.name}): review the diff, then run pytest --update-goldens"
