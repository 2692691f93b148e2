"""Nothing lost: what swarmspec writes, and where, when the file system is hostile.

Each case of the reliability pass, as a user meets it: `compile -o` naming the mission
itself (by name, `./`, an absolute path, a symbolic or a hard link); a full disk (or a size
limit, or Ctrl-C) in the middle of a write; `-o` a device, a pipe, a folder, standard output,
a binary file; a cached module cut short; the feasibility store's trim in a folder of the
user's; an output folder that cannot be written. docs/robustness.md lists them.
"""

from __future__ import annotations

import contextlib
import errno
import http.server
import json
import os
import re
import resource
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NoReturn

import jsonschema
import pytest

from swarmspec import files, locations, pipeline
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
    assert code in (0, 1, 3)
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


RUN_LINE = {"file": "m.swarm", "mission": "m", "point": "nominal", "run": 0, "seed": 7,
            "verdict": "pass", "perturbation": {}, "duration_s": 4.0, "dt_s": 0.01}
"""The fields every run line of a campaign record holds (`store.LINE_FIELDS`)."""


def test_resume_never_truncates_the_campaign_record(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    head = {"swarmspec_campaign": 1, "runs": 2}
    record = tmp_path / FILE
    whole = json.dumps(head) + "\n" + json.dumps(RUN_LINE) + "\n"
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
    assert code in (0, 1, 3)
    (module,) = cache.glob("*.py")
    module.write_bytes(b"")  # what a full disk left
    code, _, _ = cli(capsys, "simulate", "m.swarm", "--duration", "4", "--out", "run")
    assert code in (0, 1, 3) and module.stat().st_size > 0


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


# --- 7. campaigns: sizes checked before they are expanded ---------------------------------

HUGE: dict[str, tuple[tuple[str, ...], str]] = {
    "3 keys x 1000 levels": (("--perturb", "noise=0:0.999:0.001", "--perturb",
                              "actuation=0:0.999:0.001", "--perturb", "lag=0:0.999:0.001"),
                             "the --perturb grid has 1,000,000,000 points (1000 noise x 1000 "
                             "actuation x 1000 lag); at most 1,000"),
    "--runs 1e6 on a grid": (("--runs", "1000000", "--perturb", "noise=0,0.01"),
                             "= 2,000,000 runs; a campaign plans at most 1,000,000: lower "
                             "--runs"),
    "a step of 1e-320": (("--perturb", "noise=0:1:1e-320"),
                         "--perturb noise=0:1:1e-320: too many levels; at most 1000"),
}


@pytest.mark.parametrize("case", list(HUGE))
def test_a_huge_campaign_is_refused_before_it_is_planned(case: str, mission: Path) -> None:
    """In a child under a 2 GB limit: before the fix these planned, and ran out of memory
    (or raised OverflowError)."""
    options, message = HUGE[case]
    done = swarmspec("campaign", "m.swarm", "--workers", "0", "--out", "c", *options,
                     cwd=mission.parent, timeout=60)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and "I701" not in done.stderr  # nothing compiled
    assert not (mission.parent / "c").exists()


# --- 8. the scheduler: probed with a deadline on the Dask handshake -----------------------

@contextlib.contextmanager
def _silent_listener() -> Iterator[str]:
    """A TCP server on 127.0.0.1 that accepts every connection and never sends a byte."""
    server = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []

    def accept() -> None:
        with contextlib.suppress(OSError):
            while True:
                held.append(server.accept()[0])

    threading.Thread(target=accept, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for conn in held:
            conn.close()


@contextlib.contextmanager
def _http_listener() -> Iterator[str]:
    """A tiny HTTP server on 127.0.0.1 (what port 8787, the dashboard, is)."""
    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args: Any) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{server.server_port}"
    finally:
        server.shutdown()
        server.server_close()


PEERS: dict[str, tuple[Callable[[], contextlib.AbstractContextManager[str]], str]] = {
    "accepts, never answers": (_silent_listener, "accepts connections but did not answer the "
                               "Dask handshake within 2 s"),
    "an HTTP server": (_http_listener, "did not answer the Dask handshake within 2 s"),
    "tls://": (lambda: contextlib.nullcontext("tls://127.0.0.1:8786"),
               "a tls:// scheduler needs the cluster's certificates"),
    "ucx://": (lambda: contextlib.nullcontext("ucx://127.0.0.1:8786"),
               "a ucx:// scheduler needs UCX"),
}


@pytest.mark.parametrize("peer", list(PEERS))
def test_a_scheduler_that_is_not_dask_is_a_clear_error_in_seconds(
        peer: str, mission: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Before, a silent peer hung the campaign past 300 s (the timeout covered only the TCP
    connect), and the others gave tracebacks; now the probe comes before any compile."""
    from swarmspec.campaign import execute

    monkeypatch.setattr(execute, "MAX_SCHEDULER_WAIT", 2.0)
    monkeypatch.setattr(pipeline, "synthesize", no_work)
    listener, message = PEERS[peer]
    with listener() as address:
        start = time.monotonic()
        code, _, err = cli(capsys, "campaign", "m.swarm", "--scheduler", address, "--runs",
                           "1", "--out", "c")
        took = time.monotonic() - start
    assert code == 2 and message in err and address in err, err
    assert took < 10, took
    assert not (mission.parent / "c").exists()


@pytest.mark.slow  # starts a LocalCluster in a child process
def test_ctrl_c_stops_a_campaign_and_its_workers_without_a_traceback(mission: Path) -> None:
    """SIGINT to the whole process group, as a terminal sends it: each worker printed a
    traceback before."""
    out = mission.parent / "c"
    proc = subprocess.Popen([*COMMAND, "campaign", "m.swarm", "--runs", "40", "--duration", "20",
                             "--workers", "2", "--out", str(out), "--no-figures"],
                            cwd=mission.parent, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / FILE).exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert (out / FILE).exists(), "no run finished"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "the same command with --resume runs the rest" in err


# --- 9. --resume on a damaged runs.jsonl ----------------------------------------------------

@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, bytes]:
    """A finished campaign of 2 runs: the mission's path (absolute, as the record names it)
    and the record's bytes."""
    folder = tmp_path_factory.mktemp("finished")
    path = folder / "m.swarm"
    shutil.copyfile(PAPER, path)
    assert main(["campaign", str(path), "--runs", "2", "--workers", "0", "--duration", "4",
                 "--no-figures", "--out", str(folder / "c")]) == 0
    return path, (folder / "c" / FILE).read_bytes()


def _lines_edited(edit: Callable[[dict[str, Any]], object]) -> Callable[[Path, bytes], str]:
    """A damage: line 2 (the first run) replaced by `edit` of it, as JSON."""
    def damage(record: Path, whole: bytes) -> str:
        head, first, *rest = whole.splitlines(keepends=True)
        line = json.loads(first)
        record.write_bytes(b"".join([head, json.dumps(edit(line)).encode() + b"\n", *rest]))
        return f"{record}:2: "
    return damage


def _raw_line(text: bytes) -> Callable[[Path, bytes], str]:
    def damage(record: Path, whole: bytes) -> str:
        head, _, *rest = whole.splitlines(keepends=True)
        record.write_bytes(b"".join([head, text + b"\n", *rest]))
        return f"{record}:2: "
    return damage


def _without(key: str) -> Callable[[dict[str, Any]], object]:
    return lambda line: {k: v for k, v in line.items() if k != key}


def _replaced(record: Path, make: Callable[[Path], None]) -> str:
    record.unlink()
    make(record)
    return f"{record}: cannot resume from it: "


DAMAGED: dict[str, tuple[Callable[[Path, bytes], str], str]] = {
    "not UTF-8": (_raw_line(b'{"file": "\xff\xfe"}'), "not UTF-8 text (byte 11 of the line)"),
    "not JSON": (_raw_line(b'{"file": '), "column 10: not JSON"),
    "a list": (_lines_edited(lambda line: [line]), "a run line is a JSON object, not [{"),
    "a number": (_raw_line(b"42"), "a run line is a JSON object, not 42"),
    "no verdict": (_lines_edited(_without("verdict")), "the run line has no 'verdict'"),
    "NaN": (_lines_edited(lambda line: {**line, "min_separation": float("nan")}),
            "NaN is not a number JSON allows"),
    "run as text": (_lines_edited(lambda line: {**line, "run": "0"}),
                    "'run' must be an integer, not \"0\""),
    "true as a run": (_lines_edited(lambda line: {**line, "run": True}),
                      "'run' must be an integer, not true"),
    "1e400": (_raw_line(b'{"min_separation": 1e400}'), "the run line has no 'file'"),
    "verdict unknown": (_lines_edited(lambda line: {**line, "verdict": "maybe"}),
                        "'verdict' must be one of pass, fail, error"),
    "failures a list": (_lines_edited(lambda line: {**line, "failures": []}),
                        "'failures' must be an object, not []"),
    "deep": (_raw_line(b"[" * 100_000 + b"]" * 100_000), "nested more than 32 deep"),
    "a line of 2 MB": (_raw_line(b" " * 2 * 2**20), "a line longer than 1,048,576 bytes"),
    "a header of another kind": (lambda r, w: (r.write_bytes(b'{"a": 1}\n' + w), f"{r}:1: ")[1],
                                 "no campaign header; this is not a campaign record"),
    "a folder": (lambda r, w: _replaced(r, Path.mkdir), "it is a folder, not a regular file"),
    "/dev/zero": (lambda r, w: _replaced(r, lambda p: p.symlink_to("/dev/zero")),
                  "it is a character device, not a regular file"),
    "a FIFO": (lambda r, w: _replaced(r, os.mkfifo), "it is a named pipe (FIFO), not a regular "
               "file"),
}


@pytest.mark.slow  # a child process per case (a FIFO or /dev/zero could hang or fill memory)
@pytest.mark.parametrize("damage", list(DAMAGED))
def test_resume_names_the_first_bad_line_of_a_damaged_record(
        damage: str, finished: tuple[Path, bytes], tmp_path: Path) -> None:
    path, whole = finished
    record = tmp_path / "c" / FILE
    record.parent.mkdir()
    record.write_bytes(whole)
    make, message = DAMAGED[damage]
    where = make(record, whole)
    done = swarmspec("campaign", str(path), "--runs", "2", "--workers", "0", "--duration", "4",
                     "--no-figures", "--out", str(tmp_path / "c"), "--resume", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert f"error: {where}" in done.stderr and message in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    if damage not in ("a header of another kind", "a folder", "/dev/zero", "a FIFO"):
        assert "delete that line" in done.stderr


@pytest.mark.slow  # campaign runs
def test_resume_with_more_runs_runs_only_the_new_ones(finished: tuple[Path, bytes],
                                                      tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    """Issue 26: `--resume` with a larger --runs said "0 run(s) on nothing left to run"."""
    path, whole = finished
    record = tmp_path / "c" / FILE
    record.parent.mkdir()
    record.write_bytes(whole)
    argv = ("campaign", str(path), "--workers", "0", "--duration", "4", "--no-figures",
            "--out", str(tmp_path / "c"), "--resume")
    code, out, _ = cli(capsys, *argv, "--runs", "3")
    assert code == 0
    assert f"resuming {record} (runs: 2 then, 3 now): 2 of 3 run(s) recorded, 1 to run" in out
    assert "1 run(s) on this process" in out and "2 already recorded" in out
    after = record.read_bytes()
    assert after.splitlines()[1:3] == whole.splitlines()[1:3]  # the runs there are kept
    assert json.loads(after.splitlines()[0])["runs"] == 3
    assert sorted(json.loads(x)["run"] for x in after.splitlines()[1:]) == [0, 1, 2]
    code, out, _ = cli(capsys, *argv, "--runs", "3")
    assert code == 0 and "nothing left to run: all 3 run(s) were already recorded" in out
    code, out, _ = cli(capsys, *argv, "--runs", "1")
    assert code == 0 and "2 recorded run(s) are not part of this campaign" in out
    summary = json.loads((tmp_path / "c" / "summary.json").read_text("utf-8"))
    assert [g["runs"] for g in summary] == [1]
    assert len(record.read_bytes().splitlines()) == 4  # nothing dropped from the record


# --- 10. damaged feasibility store files: treated as absent, with a warning ---------------

@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    """The store's section files after one check of the paper's mission, by folder/name."""
    home = tmp_path_factory.mktemp("store")
    done = subprocess.run([*COMMAND, "check", str(PAPER)], env={**os.environ,
                          "SWARMSPEC_HOME": str(home), outcomes.SWITCH: "on"},
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    found = (home / "cache" / "feasibility").glob("*/*.json")
    return {f"{p.parent.name}/{p.name}": p.read_bytes() for p in found}


def _swapped(data: bytes) -> bytes:
    """The verdicts true and false swapped, the recorded hash left as it was."""
    return data.replace(b"true", b"T").replace(b"false", b"true").replace(b"T", b"false")


def _sparse(path: Path, size: int) -> None:
    """A file of `size` zero bytes that takes no room on disk."""
    with path.open("wb") as fh:
        fh.truncate(size)


STORE_DAMAGE: dict[str, tuple[Callable[[Path, bytes], object], str]] = {
    "200,000 deep": (lambda p, d: p.write_bytes(b"[" * 200_000 + b"]" * 200_000),
                     "not a section of the store (lists and objects nested more than 32 deep)"),
    "answers 200,000 deep": (lambda p, d: p.write_bytes(d.partition(b"\n")[0] + b"\n"
                                                        + b"[" * 200_000),
                             "its answers do not match the hash it records"),
    "true and false swapped": (lambda p, d: p.write_bytes(_swapped(d)),
                               "its answers do not match the hash it records"),
    "cut short": (lambda p, d: p.write_bytes(d[:len(d) // 2]),
                  "its answers do not match the hash it records"),
    "a FIFO": (lambda p, d: os.mkfifo(p), "cannot read it: it is a named pipe (FIFO)"),
    "/dev/zero": (lambda p, d: p.symlink_to("/dev/zero"),
                  "cannot read it: it is a character device"),
    "100 MB": (lambda p, d: _sparse(p, 100 * 2**20), "cannot read it: it holds 104,857,600 "
               "bytes, more than the 67,108,864 accepted"),
}


@pytest.mark.slow  # two checks in a child each (a FIFO could hang, /dev/zero fill memory)
@pytest.mark.parametrize("damage", list(STORE_DAMAGE))
def test_a_damaged_store_section_is_ignored_with_a_warning(
        damage: str, stored: dict[str, bytes], tmp_path: Path) -> None:
    """Before: a RecursionError in every later check, a hang, MemoryError, or the swapped
    verdicts trusted."""
    sections = tmp_path / "cache" / "feasibility"
    for name, data in stored.items():
        (sections / name).parent.mkdir(parents=True, exist_ok=True)
        (sections / name).write_bytes(data)
    damaged = [sections / name for name in stored if name.endswith("/outcome.json")
               or name.endswith("/failure.json")]
    make, message = STORE_DAMAGE[damage]
    for path in damaged:
        data = path.read_bytes()
        path.unlink()
        make(path, data)
    env = {**os.environ, "SWARMSPEC_HOME": str(tmp_path), outcomes.SWITCH: "on"}
    start = time.monotonic()
    done = subprocess.run([*COMMAND, "check", str(PAPER)], env=env, capture_output=True,
                          text=True, timeout=300, check=False, preexec_fn=lambda: resource.
                          setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30)))
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert time.monotonic() - start < 120
    read = [path for path in damaged if f"{path}: warning: {message}" in done.stderr]
    assert read, done.stderr  # (a fingerprint the check no longer asks for is not read)
    assert "the feasibility store ignores it" in done.stderr
    if damage not in ("a FIFO", "/dev/zero"):  # a special file is never replaced
        for path in read:  # the next save replaced it with the answers simulated again
            assert outcomes._answers(path.read_bytes()), path
    again = subprocess.run([*COMMAND, "check", str(PAPER)], env=env, capture_output=True,
                           text=True, timeout=300, check=False)
    assert again.returncode == 0 and "Traceback" not in again.stderr
    if damage not in ("a FIFO", "/dev/zero"):
        assert "warning" not in again.stderr, again.stderr
    assert temporaries(tmp_path) == []


# --- 11. a run folder holds only its own run's files --------------------------------------

@pytest.mark.slow  # simulations with figures
def test_a_reused_run_folder_keeps_no_figures_of_the_previous_run(
        mission: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = mission.parent / "run"
    code, _, _ = cli(capsys, "simulate", "m.swarm", "--duration", "4", "--out", "run", "--plot")
    assert code in (0, 1, 3)
    assert {"run.png", "strip.png", "abstract.png"} <= {p.name for p in run.iterdir()}
    (run / "notes.txt").write_text("mine\n")  # the user's: never removed
    (run / "strip.png").write_bytes(b"edited by the user")  # changed since: kept
    code, _, _ = cli(capsys, "simulate", "m.swarm", "--duration", "4", "--seed", "3",
                     "--out", "run")
    assert code in (0, 1, 3)
    assert sorted(p.name for p in run.iterdir()) == sorted(
        ["trajectory.npz", "trajectory.csv", "word.jsonl", "run.json", "report.json",
         "notes.txt", "strip.png", files.MANIFEST])
    assert (run / "strip.png").read_bytes() == b"edited by the user"
    manifest = json.loads((run / files.MANIFEST).read_text("utf-8"))
    assert sorted(manifest["files"]) == ["report.json", "run.json", "trajectory.csv",
                                         "trajectory.npz", "word.jsonl"]


# --- 12. scenarios: late events named, big files in bounded memory -----------------------

LATE = """{"description": "two events after a 4 s run",
 "events": [
   {"time": 1, "set": {"battery": false}},
   {"time": 500,
    "set": {"battery": true}},
   {"time": 90, "set": {"battery": false}}
 ]}
"""


def test_scenario_events_after_the_run_are_named_with_their_line(
        mission: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (mission.parent / "late.json").write_text(LATE)
    code, _, err = cli(capsys, "simulate", "m.swarm", "--inputs", "late.json", "--duration",
                       "4", "--out", "run")
    assert code in (0, 1, 3)
    assert ("late.json:6: warning: the event at t = 90 s comes after the run's end (4 s) and "
            "is never applied; give a --duration of at least 90 s") in err
    assert "late.json:4: warning: the event at t = 500 s" in err
    assert "late.json:3:" not in err


@pytest.mark.slow  # validating 4 MB of events takes 10-20 s
def test_a_4_mb_scenario_of_bad_events_stays_in_bounded_memory(mission: Path) -> None:
    """Every schema error of the file was kept and sorted: 481 MB at its peak for this file
    before, 134 MB (of which about 130 MB the child's imports) now."""
    events = [{"time": k * 0.01, "set": {"batery": 1}} for k in range(97_000)]
    scenario = mission.parent / "big.json"
    scenario.write_text(json.dumps({"events": events}))
    assert 4_000_000 < scenario.stat().st_size <= 4 * 2**20  # just under the size limit
    # The child's own peak, VmHWM, which execve resets. The rusage high-water mark does not
    # reset: a child forked from this pytest process starts with pytest's resident pages
    # (452 MB in the full suite) counted in it.
    peak = ("import atexit, re, sys; atexit.register(lambda: sys.stderr.write("
            "'VmHWM ' + re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read())[1]"
            " + chr(10))); from swarmspec.cli import main; sys.exit(main(sys.argv[1:]))")
    done = subprocess.run([sys.executable, "-c", peak, "simulate", "m.swarm", "--inputs",
                           "big.json", "--out", "run"], cwd=mission.parent,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                          timeout=300)
    err = done.stderr
    assert done.returncode == 2 and "Traceback" not in err
    assert "big.json: events[0].set: unknown input 'batery' (did you mean 'battery'?)" in err
    assert len([line for line in err.splitlines() if "big.json:" in line]) == 10
    found = re.search(r"VmHWM (\d+)", err)
    assert found is not None, err
    assert int(found[1]) < 250 * 1024, f"peak {int(found[1]) / 1024:.0f} MB"
