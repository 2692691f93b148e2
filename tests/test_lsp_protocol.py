"""`swarmspec lsp` answers every request: bad frames, parameters that do not fit, positions
out of range, the lifecycle (docs/robustness.md).

The real server, over pipes, written raw bytes (no LSP client would send these); every read
has a deadline, so a server that stops answering fails the test instead of blocking it.
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from swarmspec.limits import MAX_LSP_MESSAGE_BYTES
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


def hover(msg_id: int | str, line: Any = 0, character: Any = 0) -> Message:
    return request(msg_id, "textDocument/hover", at(line, character))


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
        started.send(frame(initialize()))
        assert "capabilities" in started.answer("init", START)["result"]
        started.send(frame({"jsonrpc": "2.0", "method": "initialized", "params": {}}))
        started.send(frame({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {
            "textDocument": {"uri": URI, "languageId": "swarm", "version": 1,
                             "text": WAREHOUSE}}}))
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
