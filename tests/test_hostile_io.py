"""Nothing lost: what swarmspec writes, and where, when the file system is hostile.

Each case of the reliability pass, as a user meets it: `compile -o` naming the mission
itself (by name, `./`, an absolute path, a symbolic or a hard link); a full disk (or a size
limit, or Ctrl-C) in the middle of a write; `-o` a device, a pipe, a folder, standard output,
a binary file; a cached module cut short; the feasibility store's trim in a folder of the
user's; an output folder that cannot be written. docs/robustness.md lists them.
"""

from __future__ import annotations

import errno
import json
import os
import re
import resource
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NoReturn

import jsonschema
import pytest

from swarmspec import locations, pipeline
from swarmspec.abstraction import outcomes
from swarmspec.campaign.store import FILE, Store
from swarmspec.cli import main
from swarmspec.codegen import emit
from swarmspec.mission import Mission
from swarmspec.simulation.simulate import load_module
from swarmspec.synthesis.strategy import Strategy

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_case.swarm"
SCHEMA = json.loads((ROOT / "docs" / "cli-output.schema.json").read_text("utf-8"))
TEMPORARY = re.compile(r"\..*(\.swarmspec-tmp-[0-9a-f]+|\.json\.[0-9]+)\Z")
"""swarmspec's temporary files (`swarmspec.files`), and the `.NAME.json.PID` ones of before."""
COMMAND = (sys.executable, "-c", "import sys; from swarmspec.cli import main; "
           "sys.exit(main(sys.argv[1:]))")


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """`swarmspec argv` in this process: exit code, stdout, stderr."""
    code = main(list(argv))
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err, captured.err
    return code, captured.out, captured.err


def swarmspec(*argv: str, cwd: Path, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """`swarmspec argv` in a child process (for what could hang or fill the memory), under a
    2 GB address-space limit."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))

    return subprocess.run([*COMMAND, *argv], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, preexec_fn=limit,
                          check=False)


def temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*") if TEMPORARY.match(p.name)]


def enospc(*args: object, **kwargs: object) -> NoReturn:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def interrupt(*args: object, **kwargs: object) -> NoReturn:
    raise KeyboardInterrupt


def no_work(*args: object, **kwargs: object) -> NoReturn:
    raise AssertionError("the command started its work before checking where it writes")


@pytest.fixture
def mission(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of the paper's mission as `m.swarm`, in the working directory."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "m.swarm"
    shutil.copyfile(PAPER, path)
    return path


@pytest.fixture(scope="module")
def synthesized() -> tuple[Mission, Strategy]:
    checked = pipeline.lint_file(PAPER)
    result = pipeline.synthesize(checked)
    assert checked.mission is not None and result.strategy is not None
    return checked.mission, result.strategy


# --- 1. -o resolving to the mission itself -----------------------------------------------

def _symlink(mission: Path) -> str:
    (mission.parent / "ctl.py").symlink_to("m.swarm")
    return "ctl.py"


def _hardlink(mission: Path) -> str:
    (mission.parent / "hard.py").hardlink_to(mission)
    return "hard.py"


ALIASES: dict[str, Callable[[Path], str]] = {
    "same name": lambda m: "m.swarm",
    "./ path": lambda m: "./m.swarm",
    "absolute path": lambda m: str(m),
    "path through ..": lambda m: f"../{m.parent.name}/m.swarm",
    "symbolic link": _symlink,
    "hard link": _hardlink,
}


@pytest.mark.parametrize("how", list(ALIASES))
def test_compile_never_writes_over_its_own_mission(how: str, mission: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    before = mission.read_bytes()
    alias = ALIASES[how](mission)
    code, _, err = cli(capsys, "compile", "m.swarm", "-o", alias)
    assert code == 2
    assert f"-o {alias} is the mission file m.swarm itself" in err and "-o m.py" in err
    assert mission.read_bytes() == before
    assert sorted(p.name for p in mission.parent.iterdir()) == \
        sorted(["m.swarm", *(["ctl.py"] if how == "symbolic link" else []),
                *(["hard.py"] if how == "hard link" else [])])


def test_the_refusal_is_one_json_document_too(mission: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "compile", "--format", "json", "m.swarm", "-o", "./m.swarm")
    doc = json.loads(out)
    jsonschema.validate(doc, SCHEMA)
    assert code == doc["exit_code"] == 2 and "is the mission file m.swarm itself" in doc["error"]
    assert mission.read_bytes() == PAPER.read_bytes()


# --- 2. atomic writes: a failed write leaves the previous file whole ----------------------

PREVIOUS = b"# the module compiled yesterday\n"


@pytest.mark.slow  # whole compiles under simulated failures
@pytest.mark.parametrize("failure", [enospc, interrupt], ids=["disk full", "Ctrl-C"])
def test_a_failed_compile_leaves_the_previous_module(failure: Callable[..., NoReturn],
                                                     mission: Path,
                                                     capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    out = mission.parent / "ctl.py"
    out.write_bytes(PREVIOUS)
    monkeypatch.setenv(outcomes.SWITCH, "off")  # no other write on the way
    monkeypatch.setattr(os, "fsync" if failure is enospc else "replace", failure)
    code, _, err = cli(capsys, "compile", "m.swarm", "-o", "ctl.py")
    if failure is enospc:
        assert code == 2
        assert "cannot write ctl.py: No space left on device" in err and "unchanged" in err
    else:
        assert code == 130
    assert out.read_bytes() == PREVIOUS
    assert temporaries(mission.parent) == []


@pytest.mark.slow  # whole compiles under simulated failures
def test_a_size_limit_mid_write_leaves_the_previous_module(mission: Path) -> None:
    """A real short write: the child may write at most 20 kB to any file (the module is
    about 80 kB), so the write fails part way, as on a full disk."""
    out = mission.parent / "ctl.py"
    out.write_bytes(PREVIOUS)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    done = subprocess.run([*COMMAND, "compile", "m.swarm", "-o", "ctl.py"], cwd=mission.parent,
                          capture_output=True, text=True, timeout=120, preexec_fn=limit,
                          check=False)
    assert done.returncode == 2, done.stderr
    assert "cannot write ctl.py: File too large" in done.stderr
    assert out.read_bytes() == PREVIOUS
    assert temporaries(mission.parent) == []


@pytest.mark.slow  # whole compiles under simulated failures
def test_a_full_disk_leaves_the_previous_run(mission: Path, capsys: pytest.CaptureFixture[str],
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    run = mission.parent / "run"
    code, _, _ = cli(capsys, "simulate", "m.swarm", "--duration", "4", "--out", "run")
    assert code in (0, 1)
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    assert {"trajectory.npz", "trajectory.csv", "word.jsonl", "run.json",
            "report.json"} <= set(before)
    monkeypatch.setenv(outcomes.SWITCH, "off")
    monkeypatch.setattr(os, "fsync", enospc)
    code, _, err = cli(capsys, "simulate", "m.swarm", "--duration", "4", "--seed", "5",
                       "--out", "run")
    assert code == 2 and "No space left on device" in err and "run" in err
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before
    assert temporaries(mission.parent) == []


def test_resume_never_truncates_the_campaign_record(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    head = {"swarmspec_campaign": 1, "runs": 2}
    record = tmp_path / FILE
    whole = json.dumps(head) + "\n" + json.dumps({"file": "m", "point": "", "run": 0}) + "\n"
    record.write_text(whole + '{"file": "m", "poi', encoding="utf-8")  # cut off by a kill
    before = record.read_bytes()
    with monkeypatch.context() as patch:
        patch.setattr(os, "replace", enospc)
        with pytest.raises(OSError, match="No space left"):
            Store(tmp_path, head, resume=True)
    assert record.read_bytes() == before
    assert temporaries(tmp_path) == []
    with Store(tmp_path, head, resume=True) as store:
        assert len(store.results) == 1
    assert record.read_text("utf-8") == whole


def test_a_full_disk_leaves_the_feasibility_store_whole(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    store = outcomes.OutcomeStore(tmp_path / ("a" * 40))
    store.put("outcome", ("move", 1), [1.0])
    store.save()
    section = tmp_path / ("a" * 40) / "outcome.json"
    before = section.read_bytes()
    store.put("outcome", ("move", 2), [2.0])
    monkeypatch.setattr(os, "replace", enospc)
    store.save()  # a full disk costs time, not correctness: nothing raised
    assert section.read_bytes() == before
    assert temporaries(tmp_path) == []  # no `.outcome.json.PID` left behind


def test_a_failed_figure_leaves_the_previous_png(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    from swarmspec.viz.plots import new_figure, save_png

    path = tmp_path / "run.png"
    path.write_bytes(b"previous png")
    monkeypatch.setattr(os, "fsync", enospc)
    with pytest.raises(OSError, match="No space left"):
        save_png(new_figure(2, 2), path)
    assert path.read_bytes() == b"previous png"
    assert temporaries(tmp_path) == []


# --- 3. -o is never read; special files and standard output -------------------------------

def _fifo(folder: Path) -> str:
    os.mkfifo(folder / "pipe")
    return "pipe"


def _folder(folder: Path) -> str:
    (folder / "sub").mkdir()
    return "sub"


SPECIAL: dict[str, tuple[Callable[[Path], str], str]] = {
    "/dev/full": (lambda d: "/dev/full", "is a character device, not a regular file"),
    "/dev/null": (lambda d: "/dev/null", "is a character device, not a regular file"),
    "named pipe": (_fifo, "is a named pipe (FIFO), not a regular file"),
    "folder": (_folder, "is a folder; give a file in it, e.g. -o sub/m.py"),
}


@pytest.mark.slow  # whole compiles under simulated failures
@pytest.mark.parametrize("what", list(SPECIAL))
def test_a_special_file_as_output_is_refused(what: str, mission: Path) -> None:
    make, message = SPECIAL[what]
    target = make(mission.parent)
    done = swarmspec("compile", "m.swarm", "-o", target, cwd=mission.parent, timeout=30)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    if what != "folder":
        assert "or -o - for standard output" in done.stderr
    assert sorted(p.name for p in mission.parent.iterdir()) == \
        sorted(["m.swarm", *([target] if target in ("pipe", "sub") else [])])


@pytest.mark.slow  # whole compiles under simulated failures
def test_dev_stdout_on_a_pipe_is_refused_not_read(mission: Path) -> None:
    done = swarmspec("compile", "m.swarm", "-o", "/dev/stdout", cwd=mission.parent, timeout=30)
    assert done.returncode == 2 and done.stdout == ""
    assert "-o /dev/stdout is a named pipe (FIFO), not a regular file" in done.stderr


def test_dash_is_standard_output(mission: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = cli(capsys, "compile", "m.swarm", "-o", "-")
    assert code == 0 and out.startswith("# Generated by swarmspec")
    assert "class Controller" in out and "wrote the module to standard output" in err
    assert not (mission.parent / "-").exists()
    code, out, _ = cli(capsys, "compile", "--format", "json", "m.swarm", "-o", "-")
    doc = json.loads(out)
    jsonschema.validate(doc, SCHEMA)
    assert code == 2 and "--format json prints its one JSON document there" in doc["error"]


def test_an_existing_binary_output_is_replaced_unread(mission: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = mission.parent / "ctl.py"
    out.write_bytes(bytes(range(256)) * 64)
    out.chmod(0o640)
    code, _, _ = cli(capsys, "compile", "m.swarm", "-o", "ctl.py")
    assert code == 0 and out.read_text("utf-8").startswith("# Generated by swarmspec")
    assert out.stat().st_mode & 0o777 == 0o640  # its permissions are kept
    link = mission.parent / "link.py"
    link.symlink_to("ctl.py")
    code, _, _ = cli(capsys, "compile", "m.swarm", "-o", "link.py")
    assert code == 0 and link.is_symlink()  # written through the link, which stays


# --- 4. the simulate cache: a module is used only if its bytes match its hash -------------

def test_a_damaged_cached_module_is_built_again(tmp_path: Path,
                                                synthesized: tuple[Mission, Strategy]) -> None:
    mission, strategy = synthesized
    path = emit.cached_module(mission, strategy, tmp_path)
    built = path.read_bytes()
    assert path.with_suffix(".sha256").is_file()
    for damage in (b"", built[:1000], built.replace(b"class Controller", b"class Controler")):
        path.write_bytes(damage)
        assert emit.cached_module(mission, strategy, tmp_path) == path
        assert path.read_bytes() == built
    path.with_suffix(".sha256").unlink()  # killed between the module and its hash
    path.write_bytes(b"")
    assert emit.cached_module(mission, strategy, tmp_path).read_bytes() == built
    assert hasattr(load_module(path), "Controller")


def test_simulate_after_a_full_disk_cut_the_cached_module(mission: Path,
                                                          capsys: pytest.CaptureFixture[str],
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    cache = mission.parent / "cache"
    monkeypatch.setattr(locations, "cache_dir", lambda: cache)
    code, _, _ = cli(capsys, "simulate", "m.swarm", "--duration", "4", "--out", "run")
    assert code in (0, 1)
    (module,) = cache.glob("*.py")
    module.write_bytes(b"")  # what a full disk left
    code, _, _ = cli(capsys, "simulate", "m.swarm", "--duration", "4", "--out", "run")
    assert code in (0, 1) and module.stat().st_size > 0


# --- 5. the feasibility store's trim deletes only its own folders -------------------------

@pytest.fixture
def linked_store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """SWARMSPEC_HOME whose cache/feasibility is a symbolic link to a folder of the user's
    with 300 folders (and 5 more with names like the store's, without its marker)."""
    home = tmp_path / "home"
    monkeypatch.setenv("SWARMSPEC_HOME", str(home))
    monkeypatch.delenv(outcomes.SWITCH, raising=False)
    mine = tmp_path / "my-projects"
    for k in range(300):
        (mine / f"project-{k}").mkdir(parents=True)
        (mine / f"project-{k}" / "notes.txt").write_text(f"project {k}\n")
    for k in range(5):
        (mine / f"{k:040x}"[::-1]).mkdir()
        (mine / f"{k:040x}"[::-1] / "outcome.json").write_text("{}\n")
    (home / "cache").mkdir(parents=True)
    (home / "cache" / "feasibility").symlink_to(mine)
    return mine


def _user_folders(mine: Path) -> list[str]:
    return sorted(p.name for p in mine.iterdir()
                  if p.name.startswith("project-") or p.name.endswith("0" * 30))


def test_trimming_never_deletes_the_users_folders(linked_store: Path) -> None:
    before = _user_folders(linked_store)
    assert len(before) == 305
    store = outcomes.OutcomeStore(outcomes.folder() / ("f" * 40))
    store.put("outcome", ("move", 1), [1.0])
    store.save()  # 306 folders, more than MAX_STORE_FINGERPRINTS (256): trims
    assert _user_folders(linked_store) == before
    assert all(list((linked_store / name).iterdir()) for name in before)
    assert (linked_store / ("f" * 40) / outcomes.MARKER).is_file()


def test_trimming_deletes_its_own_oldest_folders_only(linked_store: Path, tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(outcomes, "MAX_STORE_FINGERPRINTS", 2)
    outside = tmp_path / "outside"
    (outside / ("e" * 40)).mkdir(parents=True)  # looks like an entry of the store, marker too
    (outside / ("e" * 40) / outcomes.MARKER).write_text("")
    (outside / "keep.txt").write_text("keep\n")
    (linked_store / ("e" * 40)).symlink_to(outside / ("e" * 40))  # a link: never followed

    def save(k: int) -> Path:
        store = outcomes.OutcomeStore(outcomes.folder() / f"{k + 1:040x}")
        store.put("outcome", ("move", k), [float(k)])
        store.save()
        assert store.where is not None
        return store.where

    def age(where: Path, k: int) -> None:
        os.utime(where, ns=(10**18 + k * 10**9,) * 2)  # long ago, in an order no clock ties

    first = save(0)
    (first / "data").symlink_to(outside)  # something not the store's: the folder stays
    stale = first / ".outcome.json.4242"  # a temporary of a process killed long ago
    stale.write_text("{")
    os.utime(stale, (0, 0))
    age(first, 0)
    for k in (1, 2, 3):
        age(save(k), k)
    own = sorted(p.name for p in linked_store.iterdir() if (p / outcomes.MARKER).exists()
                 and not p.is_symlink())
    assert own == [f"{k + 1:040x}" for k in (0, 2, 3)]  # 1 went; 0 holds a foreign link
    assert not stale.exists()
    assert (outside / "keep.txt").is_file() and (outside / ("e" * 40)).is_dir()
    assert (linked_store / ("e" * 40)).is_symlink()
    assert len(_user_folders(linked_store)) == 305


# --- 6. output folders are checked before any work ----------------------------------------

COMMANDS: dict[str, tuple[str, ...]] = {
    "simulate": ("simulate", "m.swarm", "--duration", "4", "--out", "blocker/run"),
    "campaign": ("campaign", "m.swarm", "--runs", "1", "--workers", "0", "--duration", "4",
                 "--out", "blocker/campaign"),
    "demo": ("demo", "m.swarm", "--duration", "4", "--out", "blocker/demo"),
    "demo-waypoint": ("demo-waypoint", "--out", "blocker/waypoint"),
    "compile": ("compile", "m.swarm", "-o", "blocker/ctl.py"),
}


@pytest.fixture
def blocked(mission: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A file `blocker` where the outputs' folder would go; any work fails the test."""
    (mission.parent / "blocker").write_text("a file, not a folder\n")
    import swarmspec.viz.paper_figures

    monkeypatch.setattr(pipeline, "synthesize", no_work)
    monkeypatch.setattr(pipeline, "synthesize_abstraction", no_work)
    monkeypatch.setattr(swarmspec.viz.paper_figures, "fig3_trajectory", no_work)
    yield mission.parent
    assert (mission.parent / "blocker").read_text() == "a file, not a folder\n"


@pytest.mark.parametrize("command", list(COMMANDS))
def test_an_unwritable_output_folder_is_refused_before_any_work(
        command: str, blocked: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = COMMANDS[command]
    code, _, err = cli(capsys, *argv)
    option = "-o" if command == "compile" else "--out"
    assert code == 2
    assert f"error: {option} {argv[-1]}: blocker is a regular file, not a folder; choose " \
           f"another {option}" in err


def test_an_unwritable_default_folder_names_swarmspec_home(
        blocked: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SWARMSPEC_HOME", str(blocked / "blocker" / "home"))
    for argv in (("compile", "m.swarm"), ("simulate", "m.swarm", "--duration", "4")):
        code, _, err = cli(capsys, *argv)
        assert code == 2 and "blocker is a regular file, not a folder" in err
        assert "set SWARMSPEC_HOME to a writable folder" in err


def test_an_unwritable_output_folder_in_json(blocked: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "simulate", "--format", "json", *COMMANDS["simulate"][1:])
    doc: dict[str, Any] = json.loads(out)
    jsonschema.validate(doc, SCHEMA)
    assert code == doc["exit_code"] == 2
    assert doc["error"] == ("--out blocker/run: blocker is a regular file, not a folder; "
                            "choose another --out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_output_folder_is_refused(blocked: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    locked = blocked / "locked"
    locked.mkdir(mode=0o500)
    try:
        code, _, err = cli(capsys, "simulate", "m.swarm", "--out", "locked/run")
    finally:
        locked.chmod(0o700)
    assert code == 2 and "cannot create files in locked: Permission denied" in err
