"""The feasibility stage's store of answers (`abstraction.outcomes`): it saves simulations and
changes nothing else, whatever state it is in."""

from __future__ import annotations

import hashlib
import json
import os
from importlib import util
from pathlib import Path

import feasibility_record
import grimp
import pytest

from swarmspec import pipeline
from swarmspec.abstraction import feasibility, outcomes
from swarmspec.mission import Mission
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


def _stored(home: Path) -> list[Path]:
    """The store's files, of which a test that reads them needs at least one."""
    paths = sorted((home / "cache" / "feasibility").glob("*/*.json"))
    assert paths, "the store holds no file: the check wrote nothing to it"
    return paths


def _answers(path: Path) -> dict[str, object]:
    """The answers of a section file: its second line (the first holds their hash)."""
    answers = json.loads(path.read_bytes().partition(b"\n")[2])
    assert isinstance(answers, dict)
    return answers


def _write_answers(path: Path, answers: dict[str, object]) -> None:
    """A section file holding `answers`, with their hash, as the store writes one."""
    body = json.dumps(answers, sort_keys=True).encode() + b"\n"
    head = json.dumps({"format": outcomes.FORMAT, "sha256": hashlib.sha256(body).hexdigest()})
    path.write_bytes(head.encode() + b"\n" + body)


def _mission(text: str, name: str = "m.swarm") -> Mission:
    mission = pipeline.lint_source(SourceFile(name, text)).mission
    assert mission is not None
    return mission


@pytest.mark.slow  # cold checks of whole missions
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
    again = feasibility.abstract(_mission(text))
    assert again.pruned.simulations == 0 and again.feasibility is not None
    assert again.feasibility.checker.store.hits > 0


@pytest.mark.slow  # several concurrent or repeated checks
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
    assert outcomes.fingerprint(base) != outcomes.fingerprint(moved)
    wider = _mission(PAPER.replace("(-0.35, 0)", "(-0.34, 0)", 1))
    assert outcomes.fingerprint(base) != outcomes.fingerprint(wider)
    renamed = _mission(PAPER.replace("mission paper_case", "mission other"))
    assert outcomes.fingerprint(base) == outcomes.fingerprint(renamed)


@pytest.mark.slow  # cold checks of whole missions
@pytest.mark.parametrize("damage", ["not json", '{"format": 1, "answers": [1, 2]}',
                                    '{"format": 99, "answers": {}}', "garbage values"])
def test_a_damaged_store_is_ignored(damage: str, home: Path) -> None:
    expected = _record(PAPER)
    for path in _stored(home):
        if damage == "garbage values":  # with a hash that matches: decoded with care
            _write_answers(path, {k: ["x", 1, None] for k in _answers(path)})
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


@pytest.mark.slow  # several concurrent or repeated checks
def test_the_store_keeps_the_newest_fingerprints(home: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(outcomes, "MAX_STORE_FINGERPRINTS", 2)
    for settle in (4, 5, 6):
        _record(PAPER.replace("settle_time 4.0", f"settle_time {settle}.0"))
    kept = sorted(p.name for p in (home / "cache" / "feasibility").iterdir())
    assert len(kept) == 2
    newest = _mission(PAPER.replace("settle_time 4.0", "settle_time 6.0"))
    assert outcomes.fingerprint(newest)[:40] in kept
    monkeypatch.setattr(outcomes, "MAX_STORE_BYTES", 1)  # the newest is kept, whatever its size
    _record(PAPER.replace("settle_time 4.0", "settle_time 7.0"))
    assert len(list((home / "cache" / "feasibility").iterdir())) == 1


@pytest.mark.slow  # several concurrent or repeated checks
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
    for path in _stored(home):
        assert outcomes._answers(path.read_bytes())  # whole, and its hash matches
    warm = [_record(t) for t in texts]
    monkeypatch.setenv(outcomes.SWITCH, "off")
    assert [_record(t) for t in texts] == warm


@pytest.mark.slow  # cold checks of whole missions
def test_check_answers_the_same_from_the_store(home: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """`check --format json` prints the same (but for the times) cold and warm."""
    from swarmspec.cli import main

    def checked() -> dict[str, object]:
        assert main(["check", str(ROOT / "specs" / "paper_case.swarm"), "--format", "json"]) == 0
        data = json.loads(capsys.readouterr().out)
        for key in ("timings", "total_seconds", "peak_memory_mb"):
            data["result"].pop(key)
        assert isinstance(data, dict)
        return data

    assert checked() == checked()


@pytest.mark.slow  # cold checks of whole missions
def test_answers_do_not_depend_on_the_order_formations_are_declared(
        home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The fingerprint sorts the formations, so the keys name them (never their index)."""
    lines = PAPER.splitlines(keepends=True)
    declared = [i for i, line in enumerate(lines) if line.startswith("formation ")]
    swapped = list(lines)
    swapped[declared[0]], swapped[declared[-1]] = lines[declared[-1]], lines[declared[0]]
    other = "".join(swapped)
    assert outcomes.fingerprint(_mission(other)) == outcomes.fingerprint(_mission(PAPER))
    monkeypatch.setenv(outcomes.SWITCH, "off")
    alone = _record(other)
    monkeypatch.delenv(outcomes.SWITCH)
    _record(PAPER)
    assert _record(other) == alone


@pytest.mark.slow  # cold checks of whole missions
def test_every_key_names_its_formations(home: Path) -> None:
    """Keys hold formation names, never indices (which change with the declaration order
    while the fingerprint, sorting the formations, does not)."""
    import ast

    _record(PAPER)
    names = {"horizon", "vertical", "triangle"}  # first in every key of every section
    for path in _stored(home):
        for text in _answers(path):
            key = ast.literal_eval(text)
            assert {key[0], key[1]} <= names, (path.name, key)


def _grimp_upstream() -> tuple[grimp.ImportGraph, set[str]]:
    """grimp's import graph of swarmspec (import-linter's), and the modules the deciding
    modules import in it, transitively."""
    graph = grimp.build_graph("swarmspec", cache_dir=None)  # no .grimp_cache in the tree
    upstream = set(outcomes.DECIDING)
    for name in outcomes.DECIDING:
        upstream |= graph.find_upstream_modules(name)
    return graph, upstream


def _source(name: str) -> Path:
    spec = util.find_spec(name)
    assert spec is not None and spec.origin is not None, name
    return Path(spec.origin).resolve()


@pytest.mark.slow  # cold checks of whole missions
def test_a_change_to_the_deciding_code_is_a_new_fingerprint(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Answers are stale once the code that decides them changes: every module that the
    deciding modules import (transitively, as grimp sees it), `geometry.py` under `dfts.py`
    among them, is part of the fingerprint, byte for byte."""
    _, upstream = _grimp_upstream()
    assert {"swarmspec.abstraction.geometry", "swarmspec.abstraction.dfts",
            "swarmspec.abstraction.feasibility"} <= upstream
    mission = _mission(PAPER)
    outcomes.code_digest.cache_clear()
    before = outcomes.fingerprint(mission)
    real = Path.read_bytes
    unchanged = []
    for name in sorted(upstream):
        source = _source(name)

        def edited(path: Path, source: Path = source) -> bytes:
            data = real(path)
            return data + b"\n# edited\n" if path.resolve() == source else data

        monkeypatch.setattr(Path, "read_bytes", edited)
        outcomes.code_digest.cache_clear()
        try:
            if outcomes.fingerprint(mission) == before:
                unchanged.append(name)
        finally:
            monkeypatch.undo()
            outcomes.code_digest.cache_clear()
    assert not unchanged, f"editing these does not change the fingerprint: {unchanged}"
    assert outcomes.fingerprint(mission) == before


def test_the_deciding_modules_are_grimps_import_graph() -> None:
    """`outcomes` reads the graph off the source with `ast` (grimp is no runtime dependency):
    each module it covers imports what grimp says it imports, and the whole is what grimp
    finds upstream of the deciding modules, with the packages Python runs on the way."""
    graph, upstream = _grimp_upstream()
    covered = set(outcomes.deciding_modules())
    assert list(outcomes.deciding_modules()) == sorted(covered)
    for name in sorted(covered):
        assert outcomes.direct_imports(name) == graph.find_modules_directly_imported_by(name), name
    packages = {name.rpartition(".")[0] for name in upstream if "." in name}
    packages |= {name.rpartition(".")[0] for name in packages if "." in name}
    assert covered == upstream | packages


@pytest.mark.slow  # cold checks of whole missions
def test_the_module_list_is_the_same_from_any_folder(tmp_path: Path) -> None:
    """The fingerprint names modules, never paths: another process in another working
    directory computes the same one."""
    import subprocess
    import sys

    script = "from swarmspec.abstraction import outcomes; print(outcomes.code_digest())"
    env = {**os.environ, "SWARMSPEC_HOME": str(tmp_path)}
    digests = {subprocess.run([sys.executable, "-c", script], cwd=where, env=env, check=True,
                              capture_output=True, text=True).stdout.strip()
               for where in (ROOT, tmp_path, ROOT / "docs")}
    outcomes.code_digest.cache_clear()
    assert digests == {outcomes.code_digest()}
    assert len(outcomes.code_digest()) == 64


@pytest.mark.slow  # cold checks of whole missions
def test_the_scanned_imports_are_kept_and_checked_before_use(
        home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Parsing the deciding modules costs more than the rest of a warm check: their imports
    are kept in the store's folder by the hash of each file, and used only while it matches."""
    import ast

    scans = home / "cache" / "feasibility" / outcomes.SCANS
    monkeypatch.setenv(outcomes.SWITCH, "off")
    outcomes.code_digest.cache_clear()
    fresh = outcomes.code_digest()
    assert not scans.parent.exists()  # off writes nothing
    monkeypatch.delenv(outcomes.SWITCH)
    outcomes.code_digest.cache_clear()
    assert outcomes.code_digest() == fresh and scans.is_file()
    kept = json.loads(scans.read_text("utf-8"))
    assert sorted(kept["modules"]) == list(outcomes.deciding_modules())

    def unparsed(*args: object, **kwargs: object) -> object:
        raise AssertionError("parsed again")

    with monkeypatch.context() as patched:  # warm: nothing is parsed
        patched.setattr(ast, "parse", unparsed)
        outcomes.code_digest.cache_clear()
        assert outcomes.code_digest() == fresh
    # a scan whose file changed since is not used (here, dfts without its imports)
    kept["modules"]["swarmspec.abstraction.dfts"] = ["0" * 64, []]
    scans.write_text(json.dumps(kept), "utf-8")
    assert "swarmspec.abstraction.geometry" in outcomes.deciding_modules()
    for damage in ("not json", '{"format": 1, "modules": [1]}', json.dumps(
            {**kept, "modules": {"swarmspec.abstraction.dfts": [1, 2, 3]}})):
        scans.write_text(damage, "utf-8")
        outcomes.code_digest.cache_clear()
        assert outcomes.code_digest() == fresh
    outcomes.code_digest.cache_clear()


@pytest.mark.slow  # cold checks of whole missions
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
