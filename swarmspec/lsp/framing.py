"""The base protocol's frames, read robustly: bytes in, message bodies and bad frames out.

pygls reads `Content-Length: N` headers with an exact, case-sensitive pattern and, after a
frame it cannot read, waits for a header that never comes; and it reads a body of any
length into memory at once. `Framer` is fed the bytes as they arrive (no I/O of its own)
and gives back each body, or a `BadFrame` for which the server answers a ParseError, after
which it resynchronises on the next `Content-Length` header:

- a header's name is case-insensitive, its value a non-negative decimal integer of at most
  `MAX_LSP_MESSAGE_BYTES`; other headers (Content-Type) are ignored;
- a body shorter than its Content-Length cannot be told from a slow client until more bytes
  come: the tell is the next frame's header inside the body, a `Content-Length:` name
  followed by the end of its line, which no JSON text can hold (outside a string the name
  is not JSON; inside one, a raw line break is not allowed). The frame is refused there and
  reading restarts at that header, without waiting for the rest of the declared length.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

from swarmspec.limits import MAX_LSP_HEADER_BYTES, MAX_LSP_MESSAGE_BYTES

TELL = re.compile(rb'content-length[ \t]{0,16}:[^\r\n"]{0,64}\r?\n', re.IGNORECASE)
"""The start of a frame's header, as found when resynchronising."""

_OVERLAP = 128
"""Bytes kept between two searches for `TELL` (longer than any match of it)."""

_LENGTH = re.compile(rb"[0-9]+")


@dataclass(frozen=True)
class Body:
    """A frame's body, parsed as JSON (any JSON value: not necessarily a message)."""

    value: Any


@dataclass(frozen=True)
class BadFrame:
    """A frame that is refused: why, for the ParseError's message."""

    reason: str


class Framer:
    """The state of one stream: feed it bytes, get back the complete frames in them."""

    def __init__(self, limit: int = MAX_LSP_MESSAGE_BYTES) -> None:
        self.limit = limit
        self._buffer = bytearray()
        self._length: int | None = None  # reading a body of this many bytes
        self._scanned = 0  # bytes of the body already searched for TELL
        self._lost = False  # resynchronising: drop bytes up to the next TELL

    def feed(self, data: bytes) -> list[Body | BadFrame]:
        self._buffer += data
        out: list[Body | BadFrame] = []
        while True:
            if self._lost:
                if not self._resync():
                    return out
            if self._length is None:
                found = self._headers()
                if found is None:
                    return out
                if isinstance(found, BadFrame):
                    out.append(found)
                    self._lost = True
                    continue
                self._length, self._scanned = found, 0
            body = self._body()
            if body is None:
                return out
            out.append(body)

    def _resync(self) -> bool:
        """Drop everything before the next header; False if there is none yet."""
        match = TELL.search(self._buffer)
        if match is None:
            del self._buffer[:max(len(self._buffer) - _OVERLAP, 0)]
            return False
        del self._buffer[:match.start()]
        self._lost = False
        return True

    def _headers(self) -> int | BadFrame | None:
        """The declared length once the header block is complete (it is then consumed)."""
        while self._buffer[:1] == b"\n" or self._buffer[:2] == b"\r\n":  # blank lines
            del self._buffer[:2 if self._buffer[:1] == b"\r" else 1]
        end = _end_of_headers(self._buffer)
        if end is None:
            if len(self._buffer) > MAX_LSP_HEADER_BYTES:
                # dropped, but for a tail where the next header may begin
                del self._buffer[:len(self._buffer) - _OVERLAP]
                return BadFrame(f"a header block longer than {MAX_LSP_HEADER_BYTES} bytes")
            return None
        block = bytes(self._buffer[:end[0]])
        del self._buffer[:end[1]]
        length: int | None = None
        for line in block.split(b"\n"):
            name, colon, value = line.removesuffix(b"\r").partition(b":")
            if not colon:
                return BadFrame(f"not a header: {_show(line)}")
            if name.strip().lower() != b"content-length":
                continue
            value = value.strip()
            if not _LENGTH.fullmatch(value):
                return BadFrame(f"Content-Length is not a non-negative integer: {_show(value)}")
            if len(value) > 20 or int(value) > self.limit:
                return BadFrame(f"Content-Length {_show(value)} is over the limit of "
                                f"{self.limit} bytes")
            if length is not None and length != int(value):
                return BadFrame("two different Content-Length headers")
            length = int(value)
        if length is None:
            return BadFrame("no Content-Length header")
        return length

    def _body(self) -> Body | BadFrame | None:
        """The body once it is complete (then consumed), parsed; a BadFrame if it is not
        JSON or the next frame's header turns up inside it."""
        assert self._length is not None
        end = min(len(self._buffer), self._length)
        match = TELL.search(self._buffer, max(self._scanned - _OVERLAP, 0), end)
        if match is not None:
            del self._buffer[:match.start()]
            self._length = None
            return BadFrame(f"a body shorter than its Content-Length: the next header "
                            f"came after {match.start()} bytes")
        if end < self._length:
            self._scanned = end  # searched once only (a body may be megabytes)
            return None
        window = bytes(self._buffer[:end])
        del self._buffer[:end]
        self._length = None
        try:
            return Body(json.loads(window))
        except (ValueError, RecursionError) as exc:
            # perhaps short by less than a header's length, so that the next header begins
            # inside the body's end: look for it there before reading on
            self._buffer[:0] = window[-_OVERLAP:]
            self._lost = True
            return BadFrame(f"the body is not JSON: {exc}")


def _end_of_headers(buffer: bytearray) -> tuple[int, int] | None:
    """Where the header block ends and where its body begins (a blank line between)."""
    crlf, lf = buffer.find(b"\r\n\r\n"), buffer.find(b"\n\n")
    if crlf >= 0 and (lf < 0 or crlf < lf):
        return crlf, crlf + 4
    if lf >= 0:
        return lf, lf + 2
    return None


def _show(value: bytes) -> str:
    text = value.decode("utf-8", "replace")
    return repr(text if len(text) <= 40 else text[:40] + "...")
