"""README.md and docs/*.md: every relative link points at a file of this repository, and
the README's layout names every module."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_relative_links_stay_inside_the_repository_and_exist() -> None:
    dead = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in LINK.findall(page.read_text("utf-8")):
            if target.startswith(("http://", "https://", "mailto:", "#")):
                continue
            path = (page.parent / target.split("#", 1)[0]).resolve()
            if not path.is_relative_to(ROOT) or not path.exists():
                dead.append(f"{page.relative_to(ROOT)}: {target}")
    assert dead == []


def test_the_readme_layout_names_every_module() -> None:
    """The README's layout block names each module of the package (a new one must be
    placed there, with what it is for)."""
    readme = (ROOT / "README.md").read_text("utf-8")
    start = readme.index("```\nswarmspec/\n")
    layout = readme[start:readme.index("```\n", start + 4)]
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", layout))
    modules = sorted(p.relative_to(ROOT).as_posix()
                     for p in (ROOT / "swarmspec").rglob("*.py") if p.name != "__init__.py")
    missing = [m for m in modules if Path(m).stem not in words]
    assert missing == [], f"README.md's layout leaves out {missing}"
