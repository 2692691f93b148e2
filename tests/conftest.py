"""Shared test options: `pytest --update-goldens` (or SWARMSPEC_UPDATE_GOLDENS=1)
rewrites golden files from the current output instead of comparing with them."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis.configuration import set_hypothesis_home_dir

from swarmspec import locations
from swarmspec.mission import Mission
from swarmspec.simulation.contract import ControllerModule

ROOT = Path(__file__).resolve().parent.parent

# Hypothesis keeps its example database in ./.hypothesis by default, which is the source
# tree; it goes to the per-user folder instead (kept between runs, so failures replay).
set_hypothesis_home_dir(locations.home() / "hypothesis")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite golden files from the current output")


@pytest.fixture(autouse=True, scope="session")
def _outputs_outside_the_source_tree(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Default outputs (builds, runs, the module cache) go to a temporary SWARMSPEC_HOME."""
    os.environ["SWARMSPEC_HOME"] = str(tmp_path_factory.mktemp("swarmspec_home"))


@pytest.fixture(scope="session")
def paper_controller(tmp_path_factory: pytest.TempPathFactory
                     ) -> tuple[Mission, ControllerModule]:
    """The paper case and its compiled controller module, synthesized once per session."""
    from swarmspec.codegen import emit
    from swarmspec.frontend import load
    from swarmspec.simulation.simulate import load_module
    from swarmspec.synthesis import synthesize

    mission = load(ROOT / "specs" / "paper_case.swarm").mission
    assert mission is not None
    strategy = synthesize(mission).strategy
    assert strategy is not None
    path = emit.cached_module(mission, strategy, tmp_path_factory.mktemp("cache"))
    return mission, load_module(path)


@pytest.fixture
def update_goldens(request: pytest.FixtureRequest) -> bool:
    """True when golden files should be rewritten rather than compared."""
    return bool(request.config.getoption("--update-goldens")
                or os.environ.get("SWARMSPEC_UPDATE_GOLDENS") == "1")


@pytest.fixture
def repo_root(monkeypatch: pytest.MonkeyPatch) -> Path:
    """The repository root, made the working directory (paths in output are relative)."""
    monkeypatch.chdir(ROOT)
    return ROOT
