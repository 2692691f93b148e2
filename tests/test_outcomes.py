"""The feasibility stage's store of answers (`abstraction.outcomes`): it saves simulations and
changes nothing else, whatever state it is in."""

from __future__ import annotations

import json
import os
from pathlib import Path

import feasibility_record
import pytest

from swarmspec import pipeline
from swarmspec.abstraction import feasibility, outcomes
from swarmspec.source import SourceFile

ROOT = Path(__file__).resolve().parent.parent
PAPER = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
CAMPAIGN = dict(feasibility_record.missions())
HURRIED = CAMPAIGN["campaign_50_hurried.swarm"]


@pytest.fixture
def home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh SWARMSPEC_HOME with the store on."""
    monkeypatch.setenv("SWARMSPEC_HOME", str(tmp_path))
    monkeypatch.delenv(outcomes.SWITCH, raising=False)
    return tmp_path


def _record(text: str, name: str = "m.swarm") -> str:
    return feasibility_record.dump(feasibility_record.record(text, name))


def _mission(text: str, name: str = "m.swarm") -> object:
    mission = pipeline.lint_source(SourceFile(name, text)).mission
    assert mission is not None
    return mission


@pytest.mark.parametrize("text", [PAPER, HURRIED], ids=["paper_case", "campaign_50_hurried"])
def test_a_warm_store_decides_as_no_store_and_simulates_nothing(
        text: str, home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(outcomes.SWITCH, "off")
    without = _record(text)
    assert not (home / "cache" / "feasibility").exists()  # off writes nothing
    monkeypatch.delenv(outcomes.SWITCH)
    cold = _record(text)
    assert list((home / "cache" / "feasibility").iterdir())
    warm = _record(text)
    assert cold == without and warm == without
    again = feasibility.abstract(_mission(text))  # type: ignore[arg-type]
    assert again.pruned.simulations == 0 and again.feasibility is not None
    assert again.feasibility.checker.store.hits > 0


def test_answers_are_shared_between_maps_and_stay_exact(home: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """An answer is a function of its key: a mission decides the same whether the store holds
    another map's answers or none (the simulations run in the source cell's frame)."""
    others = [CAMPAIGN[f"campaign_{seed}_hurried.swarm"] for seed in (37, 48)]
    monkeypatch.setenv(outcomes.SWITCH, "off")
    alone = [_record(t) for t in others]
    monkeypatch.delenv(outcomes.SWITCH)
    _record(HURRIED)  # fills the store with another map's answers first
    assert [_record(t) for t in others] == alone


def test_the_fingerprint_is_what_every_answer_shares() -> None:
    base = _mission(PAPER)
    moved = _mission(PAPER.replace("settle_time 4.0", "settle_time 5.0"))
    assert outcomes.fingerprint(base) != outcomes.fingerprint(moved)  # type: ignore[arg-type]
    wider = _mission(PAPER.replace("(-0.35, 0)", "(-0.34, 0)", 1))
    assert outcomes.fingerprint(base) != outcomes.fingerprint(wider)  # type: ignore[arg-type]
    renamed = _mission(PAPER.replace("mission paper_case", "mission other"))
    assert outcomes.fingerprint(base) == outcomes.fingerprint(renamed)  # type: ignore[arg-type]


@pytest.mark.parametrize("damage", ["not json", '{"format": 1, "answers": [1, 2]}',
                                    '{"format": 99, "answers": {}}', "garbage values"])
def test_a_damaged_store_is_ignored(damage: str, home: Path) -> None:
    expected = _record(PAPER)
    for path in (home / "cache" / "feasibility").glob("*/*.json"):
        if damage == "garbage values":
            data = json.loads(path.read_text("utf-8"))
            data["answers"] = {k: ["x", 1, None] for k in data["answers"]}
            path.write_text(json.dumps(data), "utf-8")
        else:
            path.write_text(damage, "utf-8")
    assert _record(PAPER) == expected
    assert _record(PAPER) == expected  # and what the damaged run wrote back is sound


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_store_costs_time_not_correctness(home: Path) -> None:
    expected = _record(PAPER)
    store = home / "cache" / "feasibility"
    for folder in [store, *store.iterdir()]:
        folder.chmod(0o500)
    try:
        assert _record(PAPER.replace("settle_time 4.0", "settle_time 5.0")) != expected
        assert _record(PAPER) == expected
    finally:
        for folder in [store, *store.iterdir()]:
            folder.chmod(0o700)


def test_the_store_keeps_the_newest_fingerprints(home: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(outcomes, "MAX_FILES", 2)
    for settle in (4, 5, 6):
        _record(PAPER.replace("settle_time 4.0", f"settle_time {settle}.0"))
    kept = sorted(p.name for p in (home / "cache" / "feasibility").iterdir())
    assert len(kept) == 2
    newest = _mission(PAPER.replace("settle_time 4.0", "settle_time 6.0"))
    assert outcomes.fingerprint(newest)[:40] in kept  # type: ignore[arg-type]
    monkeypatch.setattr(outcomes, "MAX_BYTES", 1)  # the newest is kept, whatever its size
    _record(PAPER.replace("settle_time 4.0", "settle_time 7.0"))
    assert len(list((home / "cache" / "feasibility").iterdir())) == 1


def test_checks_writing_the_store_at_once_leave_it_sound(
        home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Campaign workers and editors check in parallel: each write replaces the file whole
    (merged with what it read), so the store stays readable and its answers right."""
    import subprocess
    import sys

    texts = [CAMPAIGN[f"campaign_{seed}_hurried.swarm"] for seed in (37, 48, 50)]
    script = ("import sys; sys.path.insert(0, sys.argv[2]); import feasibility_record as r; "
              "r.record(open(sys.argv[1]).read(), 'm.swarm')")
    paths = []
    for k, text in enumerate(texts):
        paths.append(home / f"m{k}.swarm")
        paths[-1].write_text(text, "utf-8")
    env = {**os.environ, "SWARMSPEC_HOME": str(home)}
    runs = [subprocess.Popen([sys.executable, "-c", script, str(p), str(ROOT / "tests")],
                             env=env) for p in paths for _ in range(2)]
    assert all(run.wait(timeout=600) == 0 for run in runs)
    for path in (home / "cache" / "feasibility").glob("*/*.json"):
        assert isinstance(json.loads(path.read_text("utf-8"))["answers"], dict)
    warm = [_record(t) for t in texts]
    monkeypatch.setenv(outcomes.SWITCH, "off")
    assert [_record(t) for t in texts] == warm


def test_check_answers_the_same_from_the_store(home: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """`check --format json` prints the same (but for the times) cold and warm."""
    from swarmspec.cli import main

    def checked() -> dict[str, object]:
        assert main(["check", str(ROOT / "specs" / "paper_case.swarm"), "--format", "json"]) == 0
        data = json.loads(capsys.readouterr().out)
        for key in ("timings", "total_seconds", "peak_memory_mb"):
            data["result"].pop(key)
        return data  # type: ignore[no-any-return]

    assert checked() == checked()


def test_answers_do_not_depend_on_the_order_formations_are_declared(
        home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The fingerprint sorts the formations, so the keys name them (never their index)."""
    lines = PAPER.splitlines(keepends=True)
    declared = [i for i, line in enumerate(lines) if line.startswith("formation ")]
    swapped = list(lines)
    swapped[declared[0]], swapped[declared[-1]] = lines[declared[-1]], lines[declared[0]]
    other = "".join(swapped)
    assert outcomes.fingerprint(_mission(other)) == outcomes.fingerprint(_mission(PAPER))  # type: ignore[arg-type]
    monkeypatch.setenv(outcomes.SWITCH, "off")
    alone = _record(other)
    monkeypatch.delenv(outcomes.SWITCH)
    _record(PAPER)
    assert _record(other) == alone


def test_every_key_names_its_formations(home: Path) -> None:
    """Keys hold formation names, never indices (which change with the declaration order
    while the fingerprint, sorting the formations, does not)."""
    import ast

    _record(PAPER)
    names = {"horizon", "vertical", "triangle"}  # first in every key of every section
    for path in (home / "cache" / "feasibility").glob("*/*.json"):
        for text in json.loads(path.read_text("utf-8"))["answers"]:
            key = ast.literal_eval(text)
            assert {key[0], key[1]} <= names, (path.name, key)


def test_a_change_to_the_deciding_code_is_a_new_fingerprint(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Answers are stale once the code that decides them changes: every module of
    `outcomes.CODE` is part of the fingerprint, byte for byte."""
    mission = _mission(PAPER)
    before = outcomes.fingerprint(mission)  # type: ignore[arg-type]
    real = Path.read_bytes

    def edited(path: Path) -> bytes:
        data = real(path)
        return data + b"\n# edited\n" if path.name == "feasibility.py" else data

    monkeypatch.setattr(Path, "read_bytes", edited)
    outcomes.code_digest.cache_clear()
    try:
        assert outcomes.fingerprint(mission) != before  # type: ignore[arg-type]
    finally:
        monkeypatch.undo()
        outcomes.code_digest.cache_clear()
    assert outcomes.fingerprint(mission) == before  # type: ignore[arg-type]


def test_a_mission_compiles_to_the_same_bytes_with_or_without_the_store(
        home: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
        ) -> None:
    from swarmspec.cli import main

    spec = str(ROOT / "specs" / "paper_case.swarm")
    out = {run: home / run / "paper_case.py" for run in ("none", "cold", "warm")}
    monkeypatch.setenv(outcomes.SWITCH, "off")
    assert main(["compile", spec, "-o", str(out["none"])]) == 0
    monkeypatch.delenv(outcomes.SWITCH)
    assert main(["compile", spec, "-o", str(out["cold"])]) == 0
    assert main(["compile", spec, "-o", str(out["warm"])]) == 0
    capsys.readouterr()
    none = out["none"].read_bytes()
    assert out["cold"].read_bytes() == none and out["warm"].read_bytes() == none
