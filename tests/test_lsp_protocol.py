"""`swarmspec lsp` answers every request: bad frames, parameters that do not fit, positions
out of range, the lifecycle; diagnostics as you type never wait for save-time checks, heavy
requests neither block others nor outlive a cancel, and no check outlives the server
(docs/robustness.md).

The real server, over pipes, written raw bytes (no LSP client would send these); every read
has a deadline, so a server that stops answering fails the test instead of blocking it.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import psutil  # type: ignore[import-untyped]  # no stubs; distributed depends on it
import pytest
from test_lsp_features import big_mission

from swarmspec.limits import MAX_LSP_MESSAGE_BYTES, MAX_LSP_SAVE_CHECKS
from swarmspec.lsp import lifeline
from swarmspec.lsp.framing import BadFrame, Body, Framer

ROOT = Path(__file__).resolve().parent.parent
SERVER = [str(Path(sys.executable).with_name("swarmspec")), "lsp", "--stdio"]
WAREHOUSE = (ROOT / "specs" / "warehouse.swarm").read_text("utf-8")
URI = (ROOT / "specs" / "warehouse.swarm").as_uri()
START = 60.0  # seconds the server may take to start and answer initialize on a busy machine
WAIT = 20.0  # ... and to answer anything else (normally milliseconds)

Message = dict[str, Any]


def frame(message: Message) -> bytes:
    body = json.dumps(message).encode()
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def request(msg_id: int | str, method: str, params: Any = None) -> Message:
    return {"jsonrpc": "2.0", "id": msg_id, "method": method, "params": params}


def initialize(msg_id: int | str = "init") -> Message:
    return request(msg_id, "initialize", {"processId": None, "rootUri": None,
                                          "capabilities": {}})


def at(line: Any, character: Any) -> Message:
    return {"textDocument": {"uri": URI}, "position": {"line": line, "character": character}}


def hover(msg_id: int | str, line: Any = 0, character: Any = 0, uri: str = URI) -> Message:
    return request(msg_id, "textDocument/hover", at(line, character) | {
        "textDocument": {"uri": uri}})


def notification(method: str, params: Any) -> Message:
    return {"jsonrpc": "2.0", "method": method, "params": params}


def did_open(uri: str, text: str) -> Message:
    return notification("textDocument/didOpen", {"textDocument": {
        "uri": uri, "languageId": "swarm", "version": 1, "text": text}})


def did_change(uri: str, text: str, version: int) -> Message:
    return notification("textDocument/didChange", {
        "textDocument": {"uri": uri, "version": version}, "contentChanges": [{"text": text}]})


class Server:
    """A server process and what it has written but not been read yet."""

    def __init__(self) -> None:
        self.process = subprocess.Popen(SERVER, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL)
        self.buffer = b""

    def send(self, data: bytes) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(data)
        self.process.stdin.flush()

    def _more(self, deadline: float) -> None:
        assert self.process.stdout is not None
        fd = self.process.stdout.fileno()
        ready, _, _ = select.select([fd], [], [], max(deadline - time.monotonic(), 0))
        assert ready, "the server did not answer in time"
        data = os.read(fd, 65536)
        assert data, f"the server closed its output (exit code {self.process.poll()})"
        self.buffer += data

    def message(self, deadline: float) -> Message:
        while b"\r\n\r\n" not in self.buffer:
            self._more(deadline)
        header, _, rest = self.buffer.partition(b"\r\n\r\n")
        length = int(header.split(b"Content-Length: ")[1].split(b"\r\n")[0])
        while len(rest) < length:
            self._more(deadline)
            rest = self.buffer.partition(b"\r\n\r\n")[2]
        self.buffer = rest[length:]
        found: Message = json.loads(rest[:length])
        return found

    def responses(self, count: int, timeout: float = WAIT) -> list[Message]:
        """The next `count` responses, in order (notifications and requests skipped)."""
        deadline = time.monotonic() + timeout
        out: list[Message] = []
        while len(out) < count:
            found = self.message(deadline)
            if "method" not in found:
                out.append(found)
        return out

    def answer(self, msg_id: int | str, timeout: float = WAIT) -> Message:
        (found,) = self.responses(1, timeout)
        assert found.get("id") == msg_id, found
        return found

    def initialize(self) -> None:
        self.send(frame(initialize()))
        assert "capabilities" in self.answer("init", START)["result"]
        self.send(frame(notification("initialized", {})))

    def diagnostics(self, uri: str, version: int, timeout: float = WAIT) -> float:
        """Wait for the diagnostics of that version of the document; the seconds waited."""
        started = time.monotonic()
        while True:
            found = self.message(started + timeout)
            params = found.get("params") or {}
            if (found.get("method") == "textDocument/publishDiagnostics"
                    and params.get("uri") == uri and params.get("version") == version):
                return time.monotonic() - started

    def checks(self) -> list[psutil.Process]:
        """The save-time checks' processes: the server's grandchildren, as the fork server
        starts them."""
        server = psutil.Process(self.process.pid)
        found = []
        for process in server.children(recursive=True):
            try:
                if process.ppid() != server.pid:
                    found.append(process)
            except psutil.NoSuchProcess:  # it ended meanwhile
                pass
        return found

    def exit_code(self) -> int:
        return self.process.wait(WAIT)

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(WAIT)
        for stream in (self.process.stdin, self.process.stdout):
            if stream is not None:
                stream.close()


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    """One initialised server for the module, the warehouse open in it."""
    started = Server()
    try:
        started.initialize()
        started.send(frame(did_open(URI, WAREHOUSE)))
        yield started
    finally:
        started.stop()


def hover_text(answer: Message) -> str:
    assert "error" not in answer, answer
    result = answer["result"]
    return "" if result is None else str(result["contents"]["value"])


ALARM = next(i for i, line in enumerate(WAREHOUSE.split("\n")) if "alarm : {" in line)
ALARM_COLUMN = WAREHOUSE.split("\n")[ALARM].index("alarm : {")


def assert_answers(server: Server, msg_id: str) -> None:
    """A hover request sent now gets its (right) answer."""
    server.send(frame(hover(msg_id, ALARM, ALARM_COLUMN)))
    assert "input `alarm`" in hover_text(server.answer(msg_id))


# --- framing ------------------------------------------------------------------------------

BODY = json.dumps({"jsonrpc": "2.0", "method": "$/nothing", "params": {}}).encode()

BAD_FRAMES = {
    "short body": b"Content-Length: %d\r\n\r\n" % (len(BODY) + 60) + BODY,
    "short by less than a header": b"Content-Length: %d\r\n\r\n" % (len(BODY) + 5) + BODY,
    "length not a number": b"Content-Length: abc\r\n\r\n" + BODY,
    "negative length": b"Content-Length: -5\r\n\r\n" + BODY,
    "length over the limit": b"Content-Length: 5000000000\r\n\r\n" + BODY,
    "body not JSON": b"Content-Length: 9\r\n\r\n{jsonrpc}",
    "not a header": b"Hello there\r\n\r\n" + BODY,
    "no Content-Length": b"Content-Type: text/plain\r\n\r\n" + BODY,
}


@pytest.mark.slow  # a language server process
@pytest.mark.parametrize("name", BAD_FRAMES)
def test_bad_frame_is_answered_and_the_next_request_too(server: Server, name: str) -> None:
    server.send(BAD_FRAMES[name] + frame(hover(name, ALARM, ALARM_COLUMN)))
    refused, answer = server.responses(2)
    assert refused["id"] is None and refused["error"]["code"] == -32700, refused
    assert answer["id"] == name and "input `alarm`" in hover_text(answer)


@pytest.mark.slow  # a language server process
def test_header_names_are_case_insensitive(server: Server) -> None:
    body = json.dumps(hover("lower", ALARM, ALARM_COLUMN)).encode()
    server.send(b"content-length: %d\r\ncontent-type: application/vscode-jsonrpc; "
                b"charset=utf-8\r\n\r\n" % len(body) + body)
    assert "input `alarm`" in hover_text(server.answer("lower"))


@pytest.mark.slow  # a language server process
def test_not_a_message_is_answered(server: Server) -> None:
    server.send(b"Content-Length: 6\r\n\r\n[1, 2]")  # a batch, which LSP does not have
    (refused,) = server.responses(1)
    assert refused["id"] is None and refused["error"]["code"] == -32600
    assert_answers(server, "after a batch")


# --- parameters and positions -------------------------------------------------------------

@pytest.mark.slow  # a language server process
@pytest.mark.parametrize("params", [at("x", 0), {"textDocument": {"uri": URI}, "position": "x"},
                                    at(-1, 0), at(0, 2**40), {}, None],
                         ids=["line a string", "position a string", "negative line",
                              "character too large", "no params", "null params"])
def test_params_that_do_not_fit_are_invalid_params(server: Server, params: Any) -> None:
    server.send(frame(request("bad", "textDocument/hover", params)))
    answer = server.answer("bad")
    assert answer["error"]["code"] == -32602, answer
    assert_answers(server, "after bad params")


def completion_labels(server: Server, line: int, character: int) -> list[str]:
    server.send(frame(request("complete", "textDocument/completion", at(line, character))))
    answer = server.answer("complete")
    assert "error" not in answer, answer
    return [item["label"] for item in answer["result"]["items"]]


LINES = WAREHOUSE.split("\n")


EXTRA: dict[str, Message] = {"textDocument/references": {"context": {"includeDeclaration": True}},
                         "textDocument/rename": {"newName": "renamed"}}


@pytest.mark.slow  # a language server process
def test_positions_past_the_end_are_answered(server: Server) -> None:
    # completion two lines past the end raised an IndexError (-32603)
    for method in ("textDocument/hover", "textDocument/completion", "textDocument/definition",
                   "textDocument/references", "textDocument/prepareRename",
                   "textDocument/rename"):
        for line, character in ((len(LINES) + 1, 0), (len(LINES) + 10**6, 10**6), (0, 10**6)):
            server.send(frame(request("far", method,
                                      at(line, character) | EXTRA.get(method, {}))))
            answer = server.answer("far")
            assert "error" not in answer, (method, line, character, answer)


@pytest.mark.slow  # a language server process
def test_a_position_past_the_end_is_the_end(server: Server) -> None:
    end = completion_labels(server, len(LINES) - 1, len(LINES[-1]))
    assert completion_labels(server, len(LINES) + 1, 0) == end  # two lines past the end
    line = ALARM  # past the end of a line is its end
    assert (completion_labels(server, line, 10**6)
            == completion_labels(server, line, len(LINES[line])))


# --- the lifecycle ------------------------------------------------------------------------

@pytest.mark.slow  # a language server process
def test_before_initialize_and_exit_without_shutdown() -> None:
    server = Server()
    try:
        server.send(frame(hover("early")) + frame(request("early shutdown", "shutdown")))
        early, shutdown = server.responses(2, START)
        assert early["id"] == "early" and early["error"]["code"] == -32002, early
        assert shutdown["error"]["code"] == -32002, shutdown
        server.send(frame(initialize()))
        assert "capabilities" in server.answer("init")["result"]
        server.send(frame({"jsonrpc": "2.0", "method": "exit"}))
        assert server.exit_code() == 1
    finally:
        server.stop()


@pytest.mark.slow  # a language server process
def test_shutdown_then_exit() -> None:
    server = Server()
    try:
        server.send(frame(initialize()) + frame(request("down", "shutdown")) + frame(hover("late")))
        init, down, late = server.responses(3, START)
        assert "capabilities" in init["result"] and down == {"jsonrpc": "2.0", "id": "down",
                                                              "result": None}
        assert late["id"] == "late" and late["error"]["code"] == -32600, late
        server.send(frame({"jsonrpc": "2.0", "method": "exit"}))
        assert server.exit_code() == 0
    finally:
        server.stop()


# --- a busy server: save-time checks, heavy requests, cancelling, orphans -------------------

def until(condition: Callable[[], bool], timeout: float) -> bool:
    """Poll `condition` every 50 ms until it holds (True) or `timeout` seconds pass."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def gone(process: psutil.Process) -> bool:
    try:
        return not process.is_running() or bool(process.status() == psutil.STATUS_ZOMBIE)
    except psutil.NoSuchProcess:
        return True


@pytest.mark.slow  # eight save-time checks on 400 x 400 maps
def test_diagnostics_as_you_type_do_not_wait_for_save_time_checks(tmp_path: Path) -> None:
    # The checks shared the front end's thread pool: with 8 large documents open, a small one
    # got no diagnostics for 109 s.
    server = Server()
    try:
        server.initialize()
        large = [(tmp_path / f"large{k}.swarm").as_uri() for k in range(8)]
        server.send(b"".join(frame(did_open(uri, big_mission(400))) for uri in large))
        for uri in large:
            server.diagnostics(uri, 1)
        assert until(lambda: bool(server.checks()), START), "no save-time check started"
        small = (tmp_path / "small.swarm").as_uri()
        server.send(frame(did_open(small, WAREHOUSE)))
        assert server.diagnostics(small, 1) < 5.0
        server.send(frame(did_change(small, WAREHOUSE.replace("alarm", "alrm", 1), 2)))
        assert server.diagnostics(small, 2) < 5.0
        counts = []
        for _ in range(20):  # while they run, at most so many at once
            counts.append(len(server.checks()))
            time.sleep(0.1)
        assert 1 <= max(counts) <= MAX_LSP_SAVE_CHECKS, counts
    finally:
        server.stop()


LARGE = big_mission(1000) + "region everything = rect (0,0) .. (999,999)\n"
LARGE_URI = "file:///large/m.swarm"
LARGE_LINES = LARGE.split("\n")
FORMATION = next(i for i, line in enumerate(LARGE_LINES) if line.startswith("start home line"))


@pytest.fixture(scope="module")
def large() -> Iterator[Server]:
    """A server with a 1000 x 1000 map open (its save-time check cancelled)."""
    started = Server()
    try:
        started.initialize()
        started.send(frame(did_open(LARGE_URI, LARGE)))
        started.diagnostics(LARGE_URI, 1, START)
        started.send(frame(did_change(LARGE_URI, LARGE, 2)))  # the check is not needed
        started.diagnostics(LARGE_URI, 2)
        yield started
    finally:
        started.stop()


@pytest.mark.slow  # a language server process, a 1000 x 1000 map
def test_a_formation_hover_on_a_large_map_is_bounded_and_holds_up_nothing(
        large: Server) -> None:
    # It took 2.5 to 6.5 s on the event loop, and every other request waited for it.
    column = LARGE_LINES[FORMATION].index("line")
    started = time.monotonic()
    large.send(frame(hover("formation", FORMATION, column, LARGE_URI)) + frame(request(
        "definition", "textDocument/definition", {"textDocument": {"uri": LARGE_URI},
                                                  "position": {"line": FORMATION,
                                                               "character": column}})))
    first, then = large.responses(2)
    assert (first["id"], then["id"]) == ("definition", "formation")
    assert first["result"]["range"]["start"]["line"] < FORMATION
    assert time.monotonic() - started < 5.0
    assert "fits in 1000000 of 1000000 free cells: (0,0) (1,0) (2,0)" in hover_text(then)
    assert "and 999988 more" in hover_text(then)


@pytest.mark.slow  # a language server process, a 1000 x 1000 map
def test_a_hover_on_a_whole_map_region_says_it_is_not_listed(large: Server) -> None:
    line = len(LARGE_LINES) - 2
    large.send(frame(hover("region", line, LARGE_LINES[line].index("everything"), LARGE_URI)))
    text = hover_text(large.answer("region"))
    assert "1000000 cells, 1e+06 m²" in text and "not listed" in text


@pytest.mark.slow  # a language server process
def test_a_cancelled_request_is_answered_as_cancelled(server: Server) -> None:
    server.send(frame(hover("cancelled", ALARM, ALARM_COLUMN)) + frame(notification(
        "$/cancelRequest", {"id": "cancelled"})))
    answer = server.answer("cancelled")
    assert answer["error"]["code"] == -32800, answer
    assert_answers(server, "after a cancel")


@pytest.mark.slow  # a save-time check on a 1000 x 1000 map (~20 s alone)
def test_a_check_ends_when_its_server_is_killed(tmp_path: Path) -> None:
    # After a SIGKILL of the server the check ran to its end, about 30 s.
    server = Server()
    survivors: list[psutil.Process] = []
    try:
        server.initialize()
        server.send(frame(did_open((tmp_path / "m.swarm").as_uri(), big_mission(1000))))
        assert until(lambda: bool(server.checks()), START), "no save-time check started"
        time.sleep(1.0)  # into the check's work
        everything = psutil.Process(server.process.pid).children(recursive=True)
        assert not any(gone(p) for p in server.checks()), "the check ended too soon to tell"
        server.process.send_signal(signal.SIGKILL)
        until(lambda: all(gone(p) for p in everything), 5.0)
        survivors = [p for p in everything if not gone(p)]
        assert not survivors, [" ".join(p.cmdline())[-80:] for p in survivors]
    finally:
        for p in survivors:
            p.kill()
        server.stop()


def _sleep_on_a_lifeline(life: Connection) -> None:
    """A child that would sleep for a minute, held by its lifeline only (no PDEATHSIG)."""
    lifeline.hold(life, kill_with_parent=False)
    time.sleep(60)


@pytest.mark.slow  # a process of its own
def test_a_child_ends_when_its_lifeline_does() -> None:
    # The portable half of `lifeline`, on its own: the end of the pipe ends the child.
    ctx = multiprocessing.get_context("spawn")
    reader, writer = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_sleep_on_a_lifeline, args=(reader,), daemon=True)
    child.start()
    try:
        reader.close()
        child.join(1.0)
        assert child.is_alive()  # held while the writing end is open
        writer.close()
        child.join(WAIT)
        assert child.exitcode == lifeline.ORPHANED
    finally:
        child.kill()
        child.join()


# --- the framer alone ---------------------------------------------------------------------

def feed_bytewise(data: bytes) -> list[Body | BadFrame]:
    framer = Framer()
    return [found for i in range(len(data)) for found in framer.feed(data[i:i + 1])]


def test_framer_reads_frames_cut_anywhere() -> None:
    stream = frame(hover(1)) + b"\r\n" + frame(hover(2)) + BAD_FRAMES["short body"] + frame(
        hover(3)) + BAD_FRAMES["length over the limit"] + frame(hover(4))
    found = feed_bytewise(stream)
    assert [f.value["id"] if isinstance(f, Body) else "bad" for f in found] == [
        1, 2, "bad", 3, "bad", 4]
    assert Framer().feed(stream) == found


def test_framer_refuses_a_length_over_the_limit_without_reading_it() -> None:
    framer = Framer()
    (refused,) = framer.feed(b"Content-Length: %d\r\n\r\n" % (MAX_LSP_MESSAGE_BYTES + 1))
    assert isinstance(refused, BadFrame) and "over the limit" in refused.reason
    assert framer.feed(b"x" * 10**6) == []  # dropped while resynchronising, not kept
    assert len(framer._buffer) < 1000


def test_framer_keeps_a_header_inside_a_string() -> None:
    # the tell is a header line, which no JSON can hold: a mention of one is not it
    text = {"jsonrpc": "2.0", "method": "m", "params": {"text": "Content-Length: 5\r\n\r\n"}}
    assert Framer().feed(frame(text)) == [Body(text)]
    pretty = json.dumps(text | {"note": "Content-Length: 5"}, indent=1).replace("\n", "\r\n")
    data = pretty.encode()
    assert Framer().feed(b"Content-Length: %d\r\n\r\n" % len(data) + data) == [
        Body(json.loads(pretty))]


def test_framer_survives_a_header_block_over_the_limit() -> None:
    framer = Framer()
    long_header = b"Content-Length: 5\r\nX-Junk: " + b"j" * 10_000
    found = framer.feed(long_header) + framer.feed(b"\r\n\r\n" + frame(hover(1)))
    assert [type(f) for f in found] == [BadFrame, Body] and found[1] == Body(hover(1))


def test_framer_reads_a_large_body_in_chunks_quickly() -> None:
    text = "x" * (4 * 2**20)
    framer, data = Framer(), frame({"jsonrpc": "2.0", "method": "m", "params": {"t": text}})
    started = time.monotonic()
    found = [f for i in range(0, len(data), 65536) for f in framer.feed(data[i:i + 65536])]
    assert [f.value["params"]["t"] == text for f in found if isinstance(f, Body)] == [True]
    assert time.monotonic() - started < 1.0
