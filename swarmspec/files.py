"""Writing files so that nothing is lost: every file swarmspec writes goes through here.

A file is written to a temporary file in its own folder (`.NAME.swarmspec-tmp-<random>`),
flushed, synced to disk and renamed over NAME (`os.replace`, atomic on POSIX): a full disk,
a kill or a Ctrl-C leaves the previous NAME whole, or the new one, never half of one, and
the temporary is removed on any failure. An existing NAME keeps its permissions; a new one
gets the usual ones (0o666 less the umask). A symbolic link is written through: the file it
points to is replaced, the link stays.

Only regular files are replaced: a folder, a device (/dev/null, /dev/full, /dev/stdout), a
named pipe or a socket at NAME is refused (`NotRegularFileError`) rather than renamed over.
`output_file_problem` and `folder_problem` say, before any work, why a file or a folder
could not be written; they create nothing that stays.

Reading what swarmspec wrote earlier (a campaign's record, the feasibility store, a run
folder's manifest) is as careful: `open_regular` opens without blocking and refuses anything
but a regular file (a FIFO hung the reader, /dev/zero filled the memory), `read_bounded`
reads at most a given size, and `too_deep` checks JSON nesting without recursion before the
(recursive) parser sees it.

`keep_only` makes a reused output folder hold only the files of the last command that wrote
it: each such command records its files, by name and hash, in the folder's `MANIFEST`, and
removes the files the previous one recorded that it did not write again, only while they
are unchanged; a file swarmspec did not write, or one the user changed, is never removed.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import secrets
import stat
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import BinaryIO, TextIO

TEMP_TAG = ".swarmspec-tmp-"
"""In the name of every temporary file swarmspec makes: `.NAME.swarmspec-tmp-<random hex>`."""

StrPath = str | os.PathLike[str]


class NotRegularFileError(OSError):
    """The path names a folder, a device, a pipe or a socket: it is not replaced."""


def is_temporary(name: str) -> bool:
    """Whether `name` is one of swarmspec's temporary files (`.NAME.swarmspec-tmp-hex`)."""
    head, tag, tail = name.rpartition(TEMP_TAG)
    return bool(tag) and head.startswith(".") and tail.isalnum()


def kind(mode: int) -> str:
    """What a file of `st_mode` `mode` is, in words."""
    if stat.S_ISREG(mode):
        return "regular file"
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISCHR(mode):
        return "character device"
    if stat.S_ISBLK(mode):
        return "block device"
    if stat.S_ISFIFO(mode):
        return "named pipe (FIFO)"
    if stat.S_ISSOCK(mode):
        return "socket"
    return "special file"


def same_file(a: StrPath, b: StrPath) -> bool:
    """Whether `a` and `b` are the very same file (by device and inode: a symbolic link, a
    hard link, `./a`), False when either does not exist."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def _target(path: Path) -> Path:
    """The file a write to `path` replaces: the end of a chain of symbolic links."""
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def _existing_mode(target: Path) -> int | None:
    """The permission bits of the regular file at `target` (None if there is none); a
    `NotRegularFileError` for anything else."""
    try:
        st = os.stat(target)
    except FileNotFoundError:
        return None
    if not stat.S_ISREG(st.st_mode):
        raise NotRegularFileError(errno.EEXIST, f"it is a {kind(st.st_mode)}, not a regular "
                                  "file, and swarmspec only replaces regular files", str(target))
    return stat.S_IMODE(st.st_mode)


def _create_temporary(target: Path) -> tuple[int, Path]:
    """A new, empty temporary file beside `target`, opened for writing."""
    stem = target.name[:200]  # leave room for the tag in the 255-byte name limit
    for _ in range(100):
        temporary = target.with_name(f".{stem}{TEMP_TAG}{secrets.token_hex(6)}")
        try:
            fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
        except FileExistsError:
            continue
        return fd, temporary
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(target))


def _sync_folder(folder: Path) -> None:
    """Make the rename durable (best effort: some file systems cannot sync a folder)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _remove(temporary: Path) -> None:
    with contextlib.suppress(OSError):
        os.unlink(temporary)


@contextlib.contextmanager
def replacing(path: StrPath) -> Iterator[BinaryIO]:
    """A binary file to write the new content of `path` into: it replaces `path` when the
    block ends, and is removed, `path` untouched, if the block (or the write) fails."""
    target = _target(Path(path))
    mode = _existing_mode(target)
    try:
        fd, temporary = _create_temporary(target)
    except OSError as exc:
        exc.filename = str(target)  # the file the user asked for, not the temporary's name
        raise
    try:
        fh = os.fdopen(fd, "wb")
    except BaseException:
        os.close(fd)
        _remove(temporary)
        raise
    try:
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if mode is not None:
            os.chmod(temporary, mode)
        os.replace(temporary, target)
    except BaseException as exc:
        _remove(temporary)
        if isinstance(exc, OSError) and exc.filename is None:
            exc.filename = str(target)  # so that a message can name the file
        raise
    _sync_folder(target.parent)


@contextlib.contextmanager
def replacing_text(path: StrPath, *, newline: str | None = None) -> Iterator[TextIO]:
    """`replacing`, as UTF-8 text (`newline` as for `open`)."""
    import io

    with replacing(path) as raw:
        text = io.TextIOWrapper(raw, encoding="utf-8", newline=newline, write_through=True)
        try:
            yield text
            text.flush()
        finally:
            text.detach()  # `replacing` closes the file


def write_bytes(path: StrPath, data: bytes) -> None:
    """Replace the file at `path` with `data`, atomically."""
    with replacing(path) as fh:
        fh.write(data)


def write_text(path: StrPath, text: str) -> None:
    """Replace the file at `path` with `text` in UTF-8, atomically."""
    write_bytes(path, text.encode("utf-8"))


def _probe(folder: Path) -> str | None:
    """Why no file can be created in the existing folder `folder`, or None."""
    try:
        fd, temporary = _create_temporary(folder / "probe")
    except OSError as exc:
        return f"cannot create files in {folder}: {exc.strerror or exc}"
    os.close(fd)
    _remove(temporary)
    return None


def folder_problem(folder: StrPath) -> str | None:
    """Why swarmspec could not write files in `folder` (creating it and its parents if they
    are missing), or None; it creates nothing that stays."""
    here = Path(folder)
    while True:
        try:
            st = os.stat(here)
        except (FileNotFoundError, NotADirectoryError):  # missing, or under a file
            if here.parent == here:
                return f"{here} does not exist"
            here = here.parent
            continue
        except OSError as exc:
            return f"cannot use {here}: {exc.strerror or exc}"
        if not stat.S_ISDIR(st.st_mode):
            return f"{here} is a {kind(st.st_mode)}, not a folder"
        return _probe(here)


def not_regular(path: StrPath) -> str | None:
    """What is at `path` (links followed) when it is there and not a regular file: "folder",
    "character device", ...; None when it is a regular file or nothing."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return None if stat.S_ISREG(st.st_mode) else kind(st.st_mode)


def output_file_problem(path: StrPath) -> str | None:
    """Why swarmspec could not write the file `path` (through a temporary file beside it),
    or None: it is a folder or a special file, or its folder cannot be written."""
    found = not_regular(path)
    if found is not None:
        return f"{path} is a {found}, not a regular file"
    return folder_problem(_target(Path(path)).parent)


def open_regular(path: StrPath) -> BinaryIO:
    """The regular file at `path` (links followed), opened to read; a `NotRegularFileError`
    for a folder, a device, a FIFO or a socket. Opened without blocking and checked on the
    open file (fstat), so a FIFO with no writer neither hangs nor is swapped in meanwhile."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise NotRegularFileError(errno.EINVAL, f"it is a {kind(st.st_mode)}, not a "
                                      "regular file", str(path))
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


class TooLargeError(OSError):
    """A file larger than its reader accepts: it is not read."""


def read_bounded(path: StrPath, limit: int) -> bytes:
    """The bytes of the regular file at `path` (`open_regular`); a `TooLargeError` when it
    holds more than `limit` bytes (checked before reading, and again while reading, as the
    file may grow)."""
    with open_regular(path) as fh:
        size = os.fstat(fh.fileno()).st_size
        data = fh.read(limit + 1) if size <= limit else b""
        if size > limit or len(data) > limit:
            raise TooLargeError(errno.EFBIG, f"it holds {max(size, len(data)):,} bytes, more "
                                f"than the {limit:,} accepted", str(path))
    return data


_BRACKET_OR_STRING = re.compile(rb'"(?:\\.|[^"\\])*"|[\[\]{}]')


def too_deep(text: bytes | str, limit: int) -> bool:
    """Whether the JSON `text` nests lists and objects more than `limit` deep, found by a
    scan without recursion (strings skipped): Python's parser recurses once per level, and
    200,000 levels crashed it with a RecursionError."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    depth = 0
    for match in _BRACKET_OR_STRING.finditer(data):
        token = match.group()
        if token in (b"[", b"{"):
            depth += 1
            if depth > limit:
                return True
        elif token in (b"]", b"}"):
            depth -= 1
    return False


MANIFEST = ".swarmspec-files.json"
"""In an output folder: the files the last swarmspec command wrote there, with their hashes."""
MANIFEST_FORMAT = 1
MAX_MANIFEST_BYTES = 1024 * 1024


def _sha256(path: Path) -> str | None:
    """The hash of the regular file at `path` (not followed if a link), None if there is
    none."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        digest = hashlib.sha256()
        with open_regular(path) as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                digest.update(chunk)
    except OSError:
        return None
    return digest.hexdigest()


def _recorded(folder: Path) -> dict[str, str]:
    """The files the folder's manifest lists, by name, with their hashes ({} without one, or
    with a damaged one: then nothing is removed)."""
    try:
        data = read_bounded(folder / MANIFEST, MAX_MANIFEST_BYTES)
        if too_deep(data, 4):
            return {}
        manifest = json.loads(data)
    except (OSError, ValueError):
        return {}
    listed = manifest.get("files") if isinstance(manifest, dict) \
        and manifest.get("format") == MANIFEST_FORMAT else None
    if not isinstance(listed, dict):
        return {}
    return {name: digest for name, digest in listed.items()
            if isinstance(digest, str) and _plain_name(name)}


def _plain_name(name: str) -> bool:
    """A file name in the folder itself (no folder part, no `..`, not the manifest)."""
    return name not in ("", ".", "..", MANIFEST) and "/" not in name and "\0" not in name


def _record(folder: Path, listed: dict[str, str]) -> None:
    write_text(folder / MANIFEST, json.dumps({"format": MANIFEST_FORMAT, "files": listed},
                                             indent=1, sort_keys=True) + "\n")


def keep_only(folder: StrPath, written: Iterable[StrPath]) -> list[Path]:
    """Record the files `written` (in `folder`) as the folder's own, and remove the files
    the previous command recorded there that were not written again, if each is still the
    file swarmspec wrote (the same hash; never through a link); the files removed.

    Called once everything is written: a failed command leaves the previous files as they
    were. The manifest lists the old files too until they are gone, so a kill half-way
    leaves none unlisted."""
    where = Path(folder)
    new = {}
    for path in written:
        digest = _sha256(Path(path))
        if Path(path).parent == where and digest is not None:
            new[Path(path).name] = digest
    stale = {name: digest for name, digest in _recorded(where).items() if name not in new}
    if stale:
        _record(where, {**stale, **new})
    removed = []
    for name, digest in sorted(stale.items()):
        if _sha256(where / name) == digest:
            with contextlib.suppress(OSError):
                os.unlink(where / name)
                removed.append(where / name)
    _record(where, new)
    return removed
