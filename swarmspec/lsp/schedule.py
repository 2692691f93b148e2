"""When diagnostics are computed and published.

As you type: every change is analysed by the front end (milliseconds, even on a 100 x 100
map) in a worker thread, one analysis per document at a time; a version that a newer one
overtook while waiting is skipped, and a result for a version that is no longer current is
dropped, so what is published is always the document as it is.

On save (and on open): `lint`'s abstraction checks and `check`'s synthesis run in a
separate process, started from a fork server that has the compiler imported already. A
newer edit or save terminates it at once; its outcome is published only if the document is
still the version that was saved. After an edit, the diagnostics are the front end's again
until the next save.
"""

from __future__ import annotations

import asyncio
import multiprocessing
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.context import ForkServerContext, SpawnContext
from multiprocessing.process import BaseProcess

from swarmspec.diagnostics import Diagnostic, sorted_unique
from swarmspec.lsp import checks
from swarmspec.lsp.analysis import Analysis, analyse
from swarmspec.mission import Mission

Publish = Callable[[Analysis, tuple[Diagnostic, ...]], None]
Log = Callable[[str], None]


def _context() -> ForkServerContext | SpawnContext:
    """A fork server where the platform has one (fast and safe next to threads), else spawn."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["swarmspec.lsp.checks"])
        return ctx
    return multiprocessing.get_context("spawn")


@dataclass
class _Job:
    """One save-time check: its process, and whether it was cancelled (perhaps before its
    process had even started)."""

    process: BaseProcess
    cancelled: bool = False

    def stop(self) -> None:
        self.cancelled = True
        if self.process.is_alive():  # False too while it is still being started
            self.process.terminate()


def _start_and_receive(job: _Job, receiver: Connection,
                       sender: Connection) -> checks.Outcome | None:
    """Start the job and wait for its outcome; None when it was cancelled. Blocking, so it
    runs in a worker thread: the first start also starts the fork server, which imports the
    whole compiler before it answers."""
    try:
        job.process.start()
        sender.close()
        if job.cancelled:
            job.process.terminate()
        outcome: checks.Outcome = receiver.recv()
        return None if job.cancelled else outcome
    except (EOFError, OSError):
        return None  # terminated: the pipe closed without an outcome
    finally:
        receiver.close()
        if job.process.pid is not None:
            job.process.join()


@dataclass
class SaveChecks:
    """The running save-time check of each document, at most one."""

    running: dict[str, _Job] = field(default_factory=dict)
    _ctx: ForkServerContext | SpawnContext | None = None

    async def run(self, uri: str, name: str, text: str) -> checks.Outcome | None:
        """The checks' outcome, or None if they were cancelled."""
        self.cancel(uri)
        if self._ctx is None:
            self._ctx = _context()
        receiver, sender = self._ctx.Pipe(duplex=False)
        job = _Job(self._ctx.Process(target=checks.run_in_child, args=(sender, name, text),
                                     daemon=True))
        self.running[uri] = job
        try:
            return await asyncio.get_running_loop().run_in_executor(
                None, _start_and_receive, job, receiver, sender)
        finally:
            if self.running.get(uri) is job:
                del self.running[uri]

    def cancel(self, uri: str) -> None:
        job = self.running.pop(uri, None)
        if job is not None:
            job.stop()

    def cancel_all(self) -> None:
        for uri in list(self.running):
            self.cancel(uri)


@dataclass
class Scheduler:
    """Analyses documents as they change and publishes their diagnostics."""

    publish: Publish
    log: Log
    text_of: Callable[[str], tuple[str, int | None] | None]
    """The current text and version of an open document (None once it is closed)."""
    name_of: Callable[[str], str]
    analyses: dict[str, Analysis] = field(default_factory=dict)
    last_parsed: dict[str, Analysis] = field(default_factory=dict)
    """The newest analysis of each document whose text parsed (completion falls back on it)."""
    last_mission: dict[str, Mission] = field(default_factory=dict)
    """The mission of each document's newest version without errors (hover falls back on
    it)."""
    saved: dict[str, tuple[int | None, tuple[Diagnostic, ...]]] = field(default_factory=dict)
    save_checks: SaveChecks = field(default_factory=SaveChecks)
    _locks: dict[str, asyncio.Lock] = field(default_factory=dict)

    def current(self, uri: str) -> Analysis | None:
        """The analysis of the document as it is now, if there is one yet."""
        analysis = self.analyses.get(uri)
        now = self.text_of(uri)
        if analysis is None or now is None or analysis.version != now[1]:
            return None
        return analysis

    async def changed(self, uri: str) -> None:
        """A new version: the save-time diagnostics no longer apply; analyse it."""
        self.save_checks.cancel(uri)
        self.saved.pop(uri, None)
        await self.analyse(uri)

    async def analyse(self, uri: str) -> Analysis | None:
        lock = self._locks.setdefault(uri, asyncio.Lock())
        await asyncio.sleep(0)  # let queued changes arrive: only the newest is analysed
        async with lock:
            now = self.text_of(uri)
            if now is None:
                return None
            text, version = now
            done = self.analyses.get(uri)
            if done is not None and done.version == version:
                return done  # analysed (and published) while this call waited
            done = await asyncio.get_running_loop().run_in_executor(
                None, analyse, uri, self.name_of(uri), text, version)
            if not self._is_current(uri, version):
                return None
            self.analyses[uri] = done
            if done.tree is not None:
                self.last_parsed[uri] = done
            if done.mission is not None:
                self.last_mission[uri] = done.mission
            self._publish(uri, done)
            return done

    async def saved_or_opened(self, uri: str) -> None:
        """Run the save-time checks on the document as it is; publish what they find."""
        now = self.text_of(uri)
        if now is None:
            return
        text, version = now
        outcome = await self.save_checks.run(uri, self.name_of(uri), text)
        if outcome is None or not self._is_current(uri, version):
            return
        self.log(f"swarmspec check {self.name_of(uri)}: {outcome.summary}")
        self.saved[uri] = (version, (*outcome.diagnostics, *outcome.verdict))
        analysis = self.analyses.get(uri)
        if analysis is not None and analysis.version == version:
            self._publish(uri, analysis)

    def closed(self, uri: str) -> None:
        self.save_checks.cancel(uri)
        for table in (self.analyses, self.last_parsed, self.last_mission, self.saved,
                      self._locks):
            table.pop(uri, None)

    def _is_current(self, uri: str, version: int | None) -> bool:
        now = self.text_of(uri)
        return now is not None and now[1] == version

    def _publish(self, uri: str, analysis: Analysis) -> None:
        saved = self.saved.get(uri)
        extra = saved[1] if saved is not None and saved[0] == analysis.version else ()
        self.publish(analysis, tuple(sorted_unique([*analysis.diagnostics, *extra])))
