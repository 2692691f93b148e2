"""When diagnostics are computed and published.

As you type: every change is analysed by the front end (milliseconds, even on a 100 x 100
map) on a worker thread of its own, one analysis at a time; a version that a newer one
overtook while waiting is skipped, and a result for a version that is no longer current is
dropped, so what is published is always the document as it is. Nothing else runs on that
worker: save-time checks shared one pool with it, and with 8 large documents open a small
one got no diagnostics for 109 s.

On save (and on open): `lint`'s abstraction checks and `check`'s synthesis run in a
separate process, started from a fork server that has the compiler imported already, at
most `MAX_LSP_SAVE_CHECKS` at once (each waited for on a thread of their own pool). A
document has at most one check, waiting or running: a newer edit or save cancels it (a
running one is terminated at once), and the document asked last is checked first. The
outcome is published only if the document is still the version that was saved; after an
edit, the diagnostics are the front end's again until the next save. A check's process ends
when the server does, however the server ends (`lifeline`).
"""

from __future__ import annotations

import asyncio
import multiprocessing
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from multiprocessing.connection import Connection
from multiprocessing.context import ForkServerContext, SpawnContext
from multiprocessing.process import BaseProcess

from swarmspec.diagnostics import Diagnostic, sorted_unique
from swarmspec.limits import MAX_LSP_SAVE_CHECKS
from swarmspec.lsp import checks
from swarmspec.lsp.analysis import Analysis, analyse
from swarmspec.mission import Mission

Publish = Callable[[Analysis, tuple[Diagnostic, ...]], None]
Log = Callable[[str], None]
Outcome = checks.Outcome | None
"""A check's outcome, None when it was cancelled."""


def _context() -> ForkServerContext | SpawnContext:
    """A fork server where the platform has one (fast and safe next to threads), else spawn."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["swarmspec.lsp.checks"])
        return ctx
    return multiprocessing.get_context("spawn")


@dataclass
class _Job:
    """One save-time check: what it checks, its process once it is started, whether it was
    cancelled (perhaps before its process had even started), and its outcome to come."""

    name: str
    text: str
    outcome: asyncio.Future[Outcome]
    process: BaseProcess | None = None
    cancelled: bool = False

    def stop(self) -> None:
        self.cancelled = True
        if not self.outcome.done():
            self.outcome.set_result(None)
        if self.process is not None and self.process.is_alive():  # False while starting
            self.process.terminate()


def _start_and_receive(job: _Job, receiver: Connection, sender: Connection) -> Outcome:
    """Start the job's process and wait for its outcome. Blocking, so it runs on a thread of
    the checks' pool: the first start also starts the fork server, which imports the whole
    compiler before it answers."""
    assert job.process is not None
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
    """The save-time checks: at most one per document, at most `limit` running at once."""

    limit: int = MAX_LSP_SAVE_CHECKS
    waiting: dict[str, _Job] = field(default_factory=dict)
    """In the order they were asked for (the last one starts first)."""
    running: dict[str, _Job] = field(default_factory=dict)
    _busy: int = 0
    """Processes started and not yet ended (a cancelled one takes a moment to end)."""
    _ctx: ForkServerContext | SpawnContext | None = None
    _lifeline: tuple[Connection, Connection] | None = None
    """Every check's lifeline: the end it reads, and the end only this process holds."""
    _pool: ThreadPoolExecutor | None = None

    async def run(self, uri: str, name: str, text: str) -> Outcome:
        """The checks' outcome, or None if they were cancelled."""
        self.cancel(uri)
        job = _Job(name, text, asyncio.get_running_loop().create_future())
        self.waiting[uri] = job
        self._dispatch()
        return await job.outcome

    def cancel(self, uri: str) -> None:
        for table in (self.waiting, self.running):
            job = table.pop(uri, None)
            if job is not None:
                job.stop()

    def cancel_all(self) -> None:
        for uri in [*self.waiting, *self.running]:
            self.cancel(uri)

    def close(self) -> None:
        """Cancel everything and let the pool's threads go."""
        self.cancel_all()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)

    def _dispatch(self) -> None:
        """Start the waiting checks that have a place, the one asked for last first."""
        while self.waiting and self._busy < self.limit:
            uri, job = self.waiting.popitem()
            self.running[uri] = job
            self._busy += 1
            receiver, sender = self._start(job)
            pool = self._pool = self._pool or ThreadPoolExecutor(self.limit, "lsp-check")
            pool.submit(_start_and_receive, job, receiver, sender).add_done_callback(
                partial(self._ended, asyncio.get_running_loop(), uri, job))

    def _start(self, job: _Job) -> tuple[Connection, Connection]:
        """The job's process (not started yet) and the pipe its outcome comes back on."""
        if self._ctx is None:
            self._ctx = _context()
            self._lifeline = self._ctx.Pipe(duplex=False)
        assert self._lifeline is not None
        receiver, sender = self._ctx.Pipe(duplex=False)
        job.process = self._ctx.Process(
            target=checks.run_in_child, daemon=True,
            args=(sender, self._lifeline[0], self._ctx.get_start_method() == "forkserver",
                  job.name, job.text))
        return receiver, sender

    def _ended(self, loop: asyncio.AbstractEventLoop, uri: str, job: _Job,
               done: Future[Outcome]) -> None:
        """On the pool's thread: hand the outcome over to the event loop."""
        outcome = None if done.cancelled() or done.exception() else done.result()
        try:
            loop.call_soon_threadsafe(self._finish, uri, job, outcome)
        except RuntimeError:  # the loop is closed: the server has stopped
            pass

    def _finish(self, uri: str, job: _Job, outcome: Outcome) -> None:
        self._busy -= 1
        if self.running.get(uri) is job:
            del self.running[uri]
        if not job.outcome.done():
            job.outcome.set_result(None if job.cancelled else outcome)
        self._dispatch()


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
    _typing: ThreadPoolExecutor = field(
        default_factory=lambda: ThreadPoolExecutor(1, "lsp-typing"))
    """The front end's worker, for diagnostics as you type and nothing else."""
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
                self._typing, analyse, uri, self.name_of(uri), text, version)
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

    def close(self) -> None:
        """Stop every check and let the workers go."""
        self.save_checks.close()
        self._typing.shutdown(wait=False, cancel_futures=True)

    def _is_current(self, uri: str, version: int | None) -> bool:
        now = self.text_of(uri)
        return now is not None and now[1] == version

    def _publish(self, uri: str, analysis: Analysis) -> None:
        saved = self.saved.get(uri)
        extra = saved[1] if saved is not None and saved[0] == analysis.version else ()
        self.publish(analysis, tuple(sorted_unique([*analysis.diagnostics, *extra])))
