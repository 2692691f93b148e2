"""TuLiP and swarmspec agree on realizability: every spec and 60 random missions."""

from __future__ import annotations

import glob
import warnings

import pytest
from missions import random_missions

from swarmspec import synthesis as synth
from swarmspec.frontend import load

tulip_backend = pytest.importorskip("swarmspec.synthesis.tulip_backend")
pytest.importorskip("tulip")

warnings.filterwarnings("ignore")


@pytest.mark.slow  # TuLiP on every spec
@pytest.mark.parametrize("path", sorted(glob.glob("specs/*.swarm"))
                         + sorted(glob.glob("specs/unrealizable/*.swarm")))
def test_specs_agree(path: str) -> None:
    m = load(path).mission
    assert m is not None
    ours = synth.synthesize(m).realizable
    assert tulip_backend.synthesize(m, strategy=False).realizable == ours


@pytest.mark.slow  # TuLiP on random missions
def test_random_missions_agree() -> None:
    verdicts = []
    for seed, m in random_missions(60, first_seed=1000):
        ours = synth.synthesize(m).realizable
        theirs = tulip_backend.synthesize(m, strategy=False).realizable
        assert ours == theirs, f"seed {seed}: swarmspec {ours}, TuLiP {theirs}"
        verdicts.append(ours)
    assert any(verdicts) and not all(verdicts)


@pytest.mark.parametrize("fair", [True, False])
def test_gate_agrees(fair: bool) -> None:
    from test_synth import gate_mission
    m = gate_mission(fair)
    assert tulip_backend.synthesize(m, strategy=False).realizable == fair
    assert synth.synthesize(m).realizable == fair


def test_paper_case_strategy_from_tulip() -> None:
    m = load("specs/paper_case.swarm").mission
    assert m is not None
    res = tulip_backend.synthesize(m)
    assert res.realizable and res.strategy_nodes > 0
