"""The language server's stdio loop and the rules it keeps: every request gets a response.

pygls 2.1 left some requests unanswered (see docs/robustness.md): after a frame it could not
read, for parameters that did not fit their types (the error was raised while decoding, and
only logged), and after `shutdown`; requests before `initialize` failed with -32603; and
`exit` always ended the process with 0. `SwarmProtocol.receive` takes each frame's JSON
(read by `framing.Framer`) and answers, as the specification asks:

- a frame that cannot be read: ParseError (-32700), id null;
- a JSON value that is not a JSON-RPC 2.0 message: InvalidRequest (-32600), id null;
- a request before `initialize`: ServerNotInitialized (-32002); notifications before it are
  dropped, except `exit`;
- a request whose parameters do not fit the method's types: InvalidParams (-32602);
- a request after `shutdown`: InvalidRequest (-32600);
- `exit`: the process ends with 0 after `shutdown`, else 1.
"""

from __future__ import annotations

import asyncio
import logging
import os
import sys
import threading
from concurrent.futures import CancelledError
from typing import Any

import cattrs
from lsprotocol import types
from pygls.exceptions import (
    JsonRpcException,
    JsonRpcInvalidParams,
    JsonRpcInvalidRequest,
    JsonRpcParseError,
    JsonRpcServerNotInitialized,
)
from pygls.io_ import StdoutWriter
from pygls.protocol import LanguageServerProtocol
from pygls.server import JsonRPCServer

from swarmspec.lsp.framing import BadFrame, Framer

logger = logging.getLogger(__name__)

CHUNK = 64 * 1024
"""Bytes read from standard input at a time."""


class _AnsweredHere(logging.Filter):
    """Drops pygls's traceback for a message whose parameters do not fit: `receive` answers
    it with InvalidParams and logs one line (a client sending many filled the editor's log
    with tracebacks)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Unable to deserialize message")


def _message_id(value: dict[str, Any]) -> int | str | None:
    """The id to answer a message with: null unless it is a valid one."""
    found = value.get("id")
    return found if isinstance(found, (int, str)) and not isinstance(found, bool) else None


class SwarmProtocol(LanguageServerProtocol):
    """pygls's protocol, with the checks it leaves out made before a message is handled."""

    def __init__(self, server: Any, converter: cattrs.Converter) -> None:
        super().__init__(server, converter)
        self.initialized = False
        self.exit_code: int | None = None

    def refuse(self, msg_id: int | str | None, error: JsonRpcException) -> None:
        """Answer with an error (a dict, not lsprotocol's message: it would leave out a null
        id, which JSON-RPC requires for an error about a message that could not be read)."""
        self._send_data({"jsonrpc": "2.0", "id": msg_id,
                         "error": {"code": error.code, "message": error.message}})

    def receive(self, value: Any) -> None:
        """One frame's JSON value, answered whatever it holds."""
        if not isinstance(value, dict) or value.get("jsonrpc") != "2.0":
            self.refuse(None, JsonRpcInvalidRequest("not a JSON-RPC 2.0 message object"))
            return
        msg_id = _message_id(value)
        method = value.get("method")
        if "method" in value and not isinstance(method, str) or (
                "id" in value and msg_id is None and value["id"] is not None):
            self.refuse(None, JsonRpcInvalidRequest("the method must be a string and the id "
                                                    "an integer or a string"))
            return
        request = method is not None and "id" in value
        if method == types.EXIT and not request:
            self.exit_code = 0 if self._shutdown else 1
            return
        if method is not None and method != types.INITIALIZE and not self.initialized:
            if request:
                self.refuse(msg_id, JsonRpcServerNotInitialized(
                    f"{method}: the server is not initialized yet (send initialize first)"))
            return
        if request and self._shutdown:
            self.refuse(msg_id, JsonRpcInvalidRequest(f"{method}: the server is shut down"))
            return
        try:
            message = self.structure_message(value)
        except JsonRpcException as exc:
            why = f"{method}: the parameters do not fit: {_why(exc)}"
            logger.warning("refused a message: %s", why)
            if request:
                self.refuse(msg_id, JsonRpcInvalidParams(why))
            return
        if method == types.INITIALIZE:
            self.initialized = True
        self.handle_message(message)


def _why(exc: JsonRpcException) -> str:
    cause = exc.__cause__
    if isinstance(cause, cattrs.ClassValidationError):
        return "; ".join(cattrs.transform_error(cause, path="$")[:5])
    return str(cause or exc)


async def _serve(server: JsonRPCServer, protocol: SwarmProtocol, fd: int) -> None:
    loop = asyncio.get_running_loop()
    chunks: asyncio.Queue[bytes] = asyncio.Queue(maxsize=16)

    def pump() -> None:
        """Read in a daemon thread, never blocking the process's exit, from the descriptor
        (a buffered stdin would hold its lock at shutdown)."""
        while True:
            try:
                data = os.read(fd, CHUNK)
            except OSError:
                data = b""
            try:
                asyncio.run_coroutine_threadsafe(chunks.put(data), loop).result()
            except (RuntimeError, CancelledError, asyncio.CancelledError):  # the loop is gone
                return
            if not data:
                return

    threading.Thread(target=pump, name="lsp-stdin", daemon=True).start()
    framer = Framer()
    while protocol.exit_code is None:
        data = await chunks.get()
        if not data:
            break
        for frame in framer.feed(data):
            if isinstance(frame, BadFrame):
                logger.warning("refused a frame: %s", frame.reason)
                protocol.refuse(None, JsonRpcParseError(f"Parse error: {frame.reason}"))
            else:
                protocol.receive(frame.value)
            if protocol.exit_code is not None:
                break
        await asyncio.sleep(0)  # let the handlers the frames started run


def serve_stdio(server: JsonRPCServer) -> int:
    """Serve over stdin/stdout until `exit` (or the end of input); the exit code."""
    protocol = server.protocol
    assert isinstance(protocol, SwarmProtocol)
    logging.getLogger("pygls.protocol.json_rpc").addFilter(_AnsweredHere())
    protocol.set_writer(StdoutWriter(sys.stdout.buffer))
    try:
        asyncio.run(_serve(server, protocol, sys.stdin.fileno()))
    except BrokenPipeError:
        logger.error("the client closed the connection")
    finally:
        server.shutdown()  # type: ignore[no-untyped-call]  # pygls leaves it unannotated
    return 0 if protocol.exit_code is None else protocol.exit_code
