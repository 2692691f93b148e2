"""Source files: reading a .swarm file and holding its text for every stage.

Nothing here reports a `Diagnostic`: a file that cannot be read at all is a
`SourceError` (the CLI's exit code 2), everything in the text is the front end's.

Reads are bounded whatever the path names: at most the limit + 1 bytes are read
(so `/dev/zero` is "too large", not an endless read), and a pipe, FIFO or device
that sends nothing within `MAX_READ_WAIT` seconds is refused instead of waited on
forever. `-` is standard input (refused when it is a terminal).
"""

from __future__ import annotations

import os
import select
import stat
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from swarmspec.limits import MAX_FILE_BYTES, MAX_READ_WAIT

STDIN = "-"
"""The path that means standard input."""

STDIN_NAME = "<stdin>"
"""The file name diagnostics give to a mission read from standard input (unless
`--stdin-filename` names it)."""

_CHUNK = 1 << 16


class SourceError(Exception):
    """The file could not be read (missing, unreadable, not UTF-8, too large, never ready)."""


@dataclass
class SourceFile:
    """The text of one source file, split into lines for rendering."""

    name: str
    text: str
    lines: list[str] = field(init=False)

    def __post_init__(self) -> None:
        # Split on "\n" only, as the parser counts lines: `str.splitlines` would also break
        # at form feeds, U+2028 and other characters the parser treats as ordinary ones.
        self.lines = [line.removesuffix("\r") for line in self.text.split("\n")]

    def line(self, number: int) -> str | None:
        if 1 <= number <= len(self.lines):
            return self.lines[number - 1]
        return None


def size_text(n: int) -> str:
    """A size for messages, e.g. '4.0 MB (4,194,304 bytes)'."""
    return f"{n / 2**20:.1f} MB ({n:,} bytes)"


def _too_large(name: str, what: str, size: int | None, limit: int) -> SourceError:
    """The file is `size` bytes (known from stat) or, when only reading found out, more than
    `limit`."""
    if size is None:
        return SourceError(f"{name}: the input is larger than {size_text(limit)}, the limit "
                           f"for a {what}")
    return SourceError(f"{name}: the file is {size_text(size)}; the limit for a {what} is "
                       f"{size_text(limit)}")


def _kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    if stat.S_ISFIFO(mode):
        return "a pipe or FIFO"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _open(path: str) -> int:
    """A file descriptor for `path`, or SourceError saying why it cannot be opened."""
    try:
        # O_NONBLOCK: opening a FIFO nobody writes to would otherwise block right here.
        return os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except FileNotFoundError:
        raise SourceError(f"{path}: no such file") from None
    except PermissionError:
        raise SourceError(f"{path}: permission denied") from None
    except IsADirectoryError:
        raise SourceError(f"{path}: is a directory, not a file") from None
    except OSError as exc:
        raise SourceError(f"{path}: cannot open the file ({exc.strerror})") from None


def _wait_readable(fd: int, deadline: float) -> bool:
    poller = select.poll()
    poller.register(fd, select.POLLIN | select.POLLPRI)
    remaining = max(deadline - time.monotonic(), 0.0)
    return bool(poller.poll(remaining * 1000))


def _read_bounded(fd: int, name: str, limit: int, regular: bool, kind: str) -> bytes:
    """At most `limit` + 1 bytes; from a non-regular file, each wait ends at one deadline."""
    deadline = time.monotonic() + MAX_READ_WAIT
    chunks: list[bytes] = []
    total = 0
    while total <= limit:
        if not regular and not _wait_readable(fd, deadline):
            got = f"after {size_text(total)}" if total else "nothing arrived"
            raise SourceError(f"{name}: {kind} that sent no end of file within "
                              f"{MAX_READ_WAIT:g} s ({got}); swarmspec reads a regular file, "
                              "'-' for standard input, or a pipe whose writer finishes")
        try:
            chunk = os.read(fd, min(_CHUNK, limit + 1 - total))
        except BlockingIOError:
            continue
        if not chunk:
            break
        chunks.append(chunk)
        total += len(chunk)
    return b"".join(chunks)


def _read_fd(fd: int, name: str, limit: int, what: str) -> bytes:
    """The bytes behind an open file descriptor, at most `limit`, or SourceError."""
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise SourceError(f"{name}: is a directory, not a file")
        regular = stat.S_ISREG(info.st_mode)
        if regular and info.st_size > limit:
            raise _too_large(name, what, info.st_size, limit)
        data = _read_bounded(fd, name, limit, regular, _kind(info.st_mode))
    except OSError as exc:
        raise SourceError(f"{name}: cannot read the file ({exc.strerror})") from None
    if len(data) > limit:
        raise _too_large(name, what, None, limit)
    return data


def read_bytes(path: str | Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> bytes:
    """The bytes of `path` (`-`: standard input), at most `limit`; SourceError saying why not."""
    if str(path) == STDIN:
        return _stream_bytes(stdin(STDIN_NAME), STDIN_NAME, limit, what)
    fd = _open(str(path))
    try:
        return _read_fd(fd, str(path), limit, what)
    finally:
        os.close(fd)


def stdin(name: str) -> BinaryIO:
    """Standard input as bytes, or SourceError when there is none."""
    stream: BinaryIO | None = getattr(sys.stdin, "buffer", None)
    if stream is None:
        raise SourceError(f"{name}: there is no standard input to read")
    return stream


def _stream_bytes(stream: BinaryIO, name: str, limit: int, what: str) -> bytes:
    """A stream's bytes, bounded: through its file descriptor when it has one (a terminal
    refused, a silent pipe given up on after MAX_READ_WAIT), else read(limit + 1)."""
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):
        fd = None
    if fd is None:
        try:
            data = stream.read(limit + 1)
        except OSError as exc:
            raise SourceError(f"{name}: cannot read the input ({exc.strerror})") from None
        if len(data) > limit:
            raise _too_large(name, what, None, limit)
        return data
    if os.isatty(fd):
        raise SourceError(f"{name}: standard input is a terminal; pipe or redirect the file "
                          "into it, e.g. 'swarmspec lint - < mission.swarm'")
    return _read_fd(fd, name, limit, what)


def read_stream(stream: BinaryIO, name: str) -> SourceFile:
    """The mission on a stream (standard input), named `name` in messages; SourceError if it
    cannot be one."""
    return decode(_stream_bytes(stream, name, MAX_FILE_BYTES, "mission"), name)


def decode(data: bytes, name: str) -> SourceFile:
    """The UTF-8 text of `data` (a byte-order mark dropped), or SourceError saying where it is
    not UTF-8."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise SourceError(f"{name}:{line}: the file is not UTF-8 text (byte 0x{data[exc.start]:02x}"
                          f" at offset {exc.start}); save it as UTF-8") from None
    return SourceFile(name, text.removeprefix("\ufeff"))


def read_text(path: str | Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> str:
    """`read_bytes` decoded as UTF-8."""
    name = STDIN_NAME if str(path) == STDIN else str(path)
    return decode(read_bytes(path, limit, what), name).text


def read_source(path: str | Path) -> SourceFile:
    """The mission in `path` (`-`: standard input), or SourceError saying why not."""
    name = STDIN_NAME if str(path) == STDIN else str(path)
    return decode(read_bytes(path, MAX_FILE_BYTES, "mission"), name)
