"""One JSON document per command: what `--format json` prints on stdout, in every outcome.

Every command that takes `--format json` runs inside `envelope(name)`: the command records
its files, its result and, when it cannot run, why; the envelope prints exactly one document
when the command returns, fails or is interrupted, with the shape of
docs/cli-output.schema.json (version `SCHEMA_VERSION`). In text mode nothing is printed here:
the commands print their own text, as before.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from swarmspec import __version__
from swarmspec.diagnostics import Diagnostic, Severity

SCHEMA = "swarmspec-cli-output"
SCHEMA_VERSION = 1
"""Bumped on any change that could break a reader (a key removed, renamed or retyped)."""

EXIT_OK, EXIT_ERRORS, EXIT_CANNOT_RUN = 0, 1, 2
"""0 success (warnings allowed), 1 the mission has errors or fails, 2 the tool cannot run."""
EXIT_INTERRUPTED = 130


def error(message: str) -> None:
    """`error: ...` on standard error, one such line per line of `message`."""
    for line in message.splitlines() or [""]:
        print(f"error: {line}", file=sys.stderr)


@dataclass
class Output:
    """What one command reports: its files, its result, and why it could not run."""

    command: str
    json: bool = False
    files: list[dict[str, Any]] = field(default_factory=list)
    result: dict[str, Any] | None = None
    error: str | None = None
    quiet: bool = False
    """`--quiet`: info-level diagnostics are left out (warnings and errors never are)."""
    stdin_name: str | None = None
    """`--stdin-filename`: the name standard input has in messages."""

    @property
    def text(self) -> bool:
        return not self.json

    def cannot_run(self, message: str) -> int:
        """The command cannot run: say why on stderr and in the document; exit code 2."""
        error(message)
        if self.error is None:
            self.error = message
        return EXIT_CANNOT_RUN

    def refuse_file(self, name: str, message: str) -> int:
        """A file that cannot be read (missing, binary, too large, not UTF-8): exit code 2,
        said in the file's entry and, as for any exit code 2, in the document's `error` (the
        first such file's message)."""
        error(message)
        self.add_file(name, "refused", message=message)
        if self.error is None:
            self.error = message
        return EXIT_CANNOT_RUN

    def add_file(self, name: str, status: str, diagnostics: Iterable[Diagnostic] = (), *,
                 message: str | None = None, **extra: Any) -> None:
        found = list(diagnostics)
        self.files.append({
            "file": name, "status": status, "message": message,
            "diagnostics": [d.to_json() for d in found],
            "summary": {s.value: sum(d.severity is s for d in found) for s in Severity},
            **extra,
        })

    def document(self, exit_code: int) -> dict[str, Any]:
        return {
            "schema": SCHEMA, "version": SCHEMA_VERSION, "swarmspec": __version__,
            "command": self.command, "exit_code": exit_code, "ok": exit_code == EXIT_OK,
            "files": self.files, "result": self.result, "error": self.error,
        }

    def emit(self, exit_code: int) -> None:
        if self.json:
            print(json.dumps(self.document(exit_code), sort_keys=True))
            sys.stdout.flush()


Handler = Callable[[argparse.Namespace, Output], int]


def run_reported(out: Output, body: Callable[[Output], int]) -> int:
    """`body(out)`, then, with `out.json`, its document printed however `body` ended (an
    unexpected exception becomes exit code 2, its traceback on stderr, so that a script
    still gets its one document)."""
    if out.text:
        return body(out)
    try:
        code = body(out)
    except KeyboardInterrupt:
        out.error = "interrupted"
        out.emit(EXIT_INTERRUPTED)
        raise
    except Exception as exc:  # noqa: BLE001 (the document must still be printed)
        traceback.print_exc()
        out.error = f"internal error: {type(exc).__name__}: {exc}"
        code = EXIT_CANNOT_RUN
    out.emit(code)
    return code


def envelope(command: str) -> Callable[[Handler], Callable[[argparse.Namespace], int]]:
    """A command's handler run with an `Output` by `run_reported` (`--format json`: one
    document, whatever happens)."""

    def wrap(handler: Handler) -> Callable[[argparse.Namespace], int]:
        @functools.wraps(handler)
        def run(args: argparse.Namespace) -> int:
            out = Output(command, json=getattr(args, "format", "text") == "json",
                         quiet=bool(getattr(args, "quiet", False)),
                         stdin_name=getattr(args, "stdin_filename", None))
            return run_reported(out, lambda o: handler(args, o))

        return run

    return wrap


def usage_error(command: str | None, message: str) -> None:
    """Bad arguments, found before any command ran: the document says so."""
    Output(command or "", json=True, error=message).emit(EXIT_CANNOT_RUN)
