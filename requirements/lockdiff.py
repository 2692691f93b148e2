"""Print what a refreshed lock changes: `lockdiff.py OLD NEW [OLD NEW ...]`."""

from __future__ import annotations

import re
import sys
from pathlib import Path

PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)")


def pins(path: Path) -> dict[str, set[str]]:
    """Each locked package's versions (several when markers fork the resolution)."""
    found: dict[str, set[str]] = {}
    if not path.exists():
        return found
    for line in path.read_text(encoding="utf-8").splitlines():
        match = PIN.match(line)
        if match:
            found.setdefault(match[1].lower(), set()).add(match[2])
    return found


def changes(old: dict[str, set[str]], new: dict[str, set[str]]) -> list[str]:
    lines = []
    for name in sorted(old.keys() | new.keys()):
        before, after = ", ".join(sorted(old.get(name, ()))), ", ".join(sorted(new.get(name, ())))
        if before == after:
            continue
        if not before:
            lines.append(f"  + {name} {after}")
        elif not after:
            lines.append(f"  - {name} {before}")
        else:
            lines.append(f"  ~ {name} {before} -> {after}")
    return lines


def main(argv: list[str]) -> int:
    if len(argv) % 2:
        print("usage: lockdiff.py OLD NEW [OLD NEW ...]", file=sys.stderr)
        return 2
    for old, new in zip(argv[::2], argv[1::2], strict=True):
        lines = changes(pins(Path(old)), pins(Path(new)))
        print(f"{old}: {len(lines)} changed" if lines else f"{old}: unchanged")
        for line in lines:
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
