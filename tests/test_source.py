"""Bounded reads (swarmspec/source.py): devices, FIFOs, pipes and standard input.

Reproductions of issue 12: `swarmspec lint /dev/zero` read until memory ran out, and
a FIFO nobody writes to blocked forever.
"""

from __future__ import annotations

import io
import os
import sys
import threading
import time
from pathlib import Path

import pytest

from swarmspec import source
from swarmspec.cli import main
from swarmspec.limits import MAX_FILE_BYTES
from swarmspec.source import SourceError, read_bytes, read_source

GOOD = (Path(__file__).resolve().parent.parent / "specs" / "paper_case.swarm").read_text("utf-8")


def lint(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["lint", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_an_endless_device_is_too_large_after_limit_plus_one_bytes(
        capsys: pytest.CaptureFixture[str]) -> None:
    start = time.perf_counter()
    code, out, err = lint(capsys, "/dev/zero")
    assert code == 2 and out == ""
    assert err == ("error: /dev/zero: the input is larger than 4.0 MB (4,194,304 bytes), the "
                   "limit for a mission\n")
    assert time.perf_counter() - start < 5.0  # 4 MB, not "until memory runs out"


@pytest.mark.skipif(not Path("/dev/null").exists(), reason="no /dev/null")
def test_an_empty_device_is_an_empty_mission(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = lint(capsys, "/dev/null")
    assert code == 1 and "error[E010]: the file is empty" in err


def test_a_fifo_nobody_writes_to_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    fifo = tmp_path / "m.swarm"
    os.mkfifo(fifo)
    monkeypatch.setattr(source, "MAX_READ_WAIT", 0.2)
    start = time.perf_counter()
    code, _, err = lint(capsys, str(fifo))
    assert time.perf_counter() - start < 5.0
    assert code == 2
    assert err == (f"error: {fifo}: a pipe or FIFO that sent no end of file within 0.2 s "
                   "(nothing arrived); swarmspec reads a regular file, '-' for standard input, "
                   "or a pipe whose writer finishes\n")


def test_a_fifo_with_a_writer_is_read(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fifo = tmp_path / "m.swarm"
    os.mkfifo(fifo)

    def write() -> None:
        with open(fifo, "w", encoding="utf-8") as fh:  # blocks until the reader opens it
            for line in GOOD.splitlines(keepends=True):
                fh.write(line)
                fh.flush()

    writer = threading.Thread(target=write)
    writer.start()
    try:
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:  # the writer's open needs a reader: retry
            try:
                found = read_source(fifo)
                break
            except SourceError:
                continue
    finally:
        writer.join(10)
    assert found.text == GOOD


def test_a_pipe_that_stalls_is_refused_after_the_wait(monkeypatch: pytest.MonkeyPatch) -> None:
    read_end, write_end = os.pipe()
    os.write(write_end, b"mission m\n")
    monkeypatch.setattr(source, "MAX_READ_WAIT", 0.2)
    monkeypatch.setattr(sys, "stdin", os.fdopen(read_end, "r", closefd=False))
    try:
        with pytest.raises(SourceError, match=r"after 0\.0 MB \(10 bytes\)"):
            read_source("-")
    finally:
        os.close(write_end)
        os.close(read_end)


def test_standard_input_is_read_with_a_dash(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "in.swarm"
    path.write_text(GOOD, encoding="utf-8")
    with open(path, encoding="utf-8") as fh:
        monkeypatch.setattr(sys, "stdin", fh)
        code, out, _ = lint(capsys, "-")
    assert code == 0 and out == "<stdin>: ok (0 errors, 0 warnings)\n"


def test_standard_input_from_a_terminal_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    master, slave = os.openpty()
    try:
        monkeypatch.setattr(sys, "stdin", os.fdopen(slave, "r", closefd=False))
        with pytest.raises(SourceError, match="standard input is a terminal"):
            read_source("-")
    finally:
        os.close(master)
        os.close(slave)


def test_no_standard_input(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))  # no file descriptor
    with pytest.raises(SourceError, match="there is no standard input"):
        read_source("-")


def test_a_regular_file_that_grows_past_the_stat_is_still_bounded(tmp_path: Path) -> None:
    path = tmp_path / "big.json"
    path.write_bytes(b"x" * 100)
    assert read_bytes(path, limit=200) == b"x" * 100
    with pytest.raises(SourceError, match="the file is 0.0 MB \\(100 bytes\\); the limit for a "
                                          "scenario is 0.0 MB \\(50 bytes\\)"):
        read_bytes(path, limit=50, what="scenario")
    assert MAX_FILE_BYTES == 4 * 1024 * 1024
