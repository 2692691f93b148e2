"""Where a campaign's runs execute: on Dask distributed, or one after another in this process.

`OnDask()` starts a `LocalCluster` with one single-threaded worker process per core (or
`workers`); `OnDask(scheduler="tcp://host:8786")` submits to a running cluster. Each
mission's `Target` (the mission and its compiled module's text) is sent to every worker
once; runs are submitted as tasks and yielded as they finish, in whatever order.

Workers need only swarmspec's dependencies: when a worker cannot import this very
swarmspec (none installed, or another version), the client's own package is uploaded
to it as a zip (`Client.upload_file`), so every worker runs the code the client runs.

A scheduler is probed before the client connects (`probe_scheduler`): the TCP connect, the
Dask handshake and an `identity` request, each within MAX_SCHEDULER_WAIT, so a peer that
accepts and never answers, or answers in another protocol (HTTP), is a clear error in
seconds rather than a hang (Client's own timeout covers only the connect). The local
cluster's workers start with Ctrl-C ignored: the terminal sends SIGINT to every process in
its group, and each worker printed a traceback; the client catches it and closes them.
Runs are submitted a few per worker at a time (MAX_IN_FLIGHT_PER_WORKER), not all at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import signal
import socket
import tempfile
import threading
import time
import zipfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from swarmspec.campaign.spec import RunSpec, Target
from swarmspec.campaign.worker import run_one
from swarmspec.limits import MAX_IN_FLIGHT_PER_WORKER, MAX_SCHEDULER_WAIT

DEFAULT_PORT = 8786
"""The port `dask scheduler` listens on unless told otherwise (8787 is its dashboard)."""

Line = dict[str, Any]


class ExecuteError(Exception):
    """The cluster cannot be started or reached (the message says how to fix it)."""


class Serial:
    """Every run in this process, in plan order: the reference a cluster must agree with."""

    description = "this process"
    workers = 1

    def stream(self, targets: Sequence[Target], specs: Sequence[RunSpec]) -> Iterator[Line]:
        for spec in specs:
            yield run_one(targets[spec.mission], spec)

    def __enter__(self) -> Serial:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


def _package_probe() -> Callable[[], str | None]:
    """A function that hashes the swarmspec a process would import, without importing it.

    It is made here, not defined at module level, so Dask pickles it by value: a worker
    without swarmspec can run it."""

    def probe() -> str | None:
        import hashlib
        import importlib.util
        from pathlib import Path

        spec = importlib.util.find_spec("swarmspec")
        if spec is None or not spec.submodule_search_locations:
            return None
        package = Path(next(iter(spec.submodule_search_locations)))
        digest = hashlib.sha256()
        for path in sorted(package.rglob("*.py")):
            digest.update(path.relative_to(package).as_posix().encode())
            digest.update(path.read_bytes())
        return digest.hexdigest()

    return probe


def _zip_package(folder: Path, fingerprint: str) -> Path:
    """This swarmspec's source as a zip a worker can import from."""
    import swarmspec

    package = Path(swarmspec.__file__).resolve().parent
    path = folder / f"swarmspec-{fingerprint[:12]}.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for file in sorted(package.rglob("*")):
            if file.is_file() and "__pycache__" not in file.parts:
                z.write(file, Path("swarmspec") / file.relative_to(package))
    return path


class OnDask:
    """Runs on a Dask cluster: a LocalCluster by default, or the one at `scheduler`."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 connect_timeout: float | None = None) -> None:
        self._workers = workers
        self._scheduler = scheduler
        self._timeout = MAX_SCHEDULER_WAIT if connect_timeout is None else connect_timeout
        self._client: Any = None
        self._cluster: Any = None
        self.shipped = False
        """True when swarmspec itself had to be uploaded to some worker."""

    @property
    def workers(self) -> int:
        return len(self._client.scheduler_info(n_workers=-1)["workers"])

    @property
    def description(self) -> str:
        where = f"scheduler {self._scheduler}" if self._scheduler else "a LocalCluster"
        return f"{where}, {self.workers} worker(s)"

    def __enter__(self) -> OnDask:
        from distributed import Client

        try:
            if self._scheduler is None:
                self._client = Client(self._local_cluster())
            else:
                self._client = self._connect(Client)
            self._ship_swarmspec()
        except BaseException:
            self.__exit__()  # a half-started cluster must not outlive the campaign
            raise
        return self

    def _local_cluster(self) -> Any:
        from distributed import LocalCluster

        try:
            # loopback only; the scheduler's HTTP server always runs, so give it a free port
            with _interrupt_ignored():  # inherited by the worker processes it starts
                self._cluster = LocalCluster(n_workers=self._workers, threads_per_worker=1,
                                             processes=True, host="127.0.0.1",
                                             dashboard_address="127.0.0.1:0",
                                             silence_logs=logging.ERROR)
        except (OSError, RuntimeError, TimeoutError) as exc:
            raise ExecuteError(f"cannot start a local Dask cluster ({exc}); try fewer "
                               "--workers, or --workers 0 to run in this process") from None
        return self._cluster

    def _connect(self, client_type: Any) -> Any:
        assert self._scheduler is not None
        probe_scheduler(self._scheduler, self._timeout)
        try:
            client = client_type(self._scheduler, timeout=self._timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecuteError(f"cannot reach a Dask scheduler at {self._scheduler} ({exc}); "
                               "start one with 'dask scheduler' and workers with 'dask "
                               f"worker {self._scheduler}'") from None
        try:
            client.wait_for_workers(1, timeout=self._timeout)
        except TimeoutError:
            client.close()
            raise ExecuteError(f"the scheduler at {self._scheduler} has no workers; start "
                               f"some with 'dask worker {self._scheduler}'") from None
        return client

    def _ship_swarmspec(self) -> None:
        probe = _package_probe()
        here = probe()
        assert here is not None, "swarmspec is running, so it can be found"
        there = self._client.run(probe)
        if all(fingerprint == here for fingerprint in there.values()):
            return
        with tempfile.TemporaryDirectory(prefix="swarmspec-ship-") as folder:
            self._client.upload_file(str(_zip_package(Path(folder), here)))
        self.shipped = True

    def stream(self, targets: Sequence[Target], specs: Sequence[RunSpec]) -> Iterator[Line]:
        from distributed import as_completed

        sent = [self._client.scatter(t, broadcast=True) for t in targets]
        waiting = iter(specs)
        running: set[Any] = set()

        def submit(count: int) -> list[Any]:
            new = [self._client.submit(run_one, sent[s.mission], s, pure=False)
                   for s in itertools.islice(waiting, count)]
            running.update(new)
            return new

        finished = as_completed(submit(max(1, self.workers) * MAX_IN_FLIGHT_PER_WORKER))
        try:
            for future in finished:
                line = future.result()
                running.discard(future)
                future.release()
                for more in submit(1):
                    finished.add(more)
                yield line
        finally:
            self._client.cancel(list(running))

    def __exit__(self, *exc: object) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()


@contextlib.contextmanager
def _interrupt_ignored() -> Iterator[None]:
    """SIGINT ignored while the block runs (processes started meanwhile keep ignoring it);
    only the main thread can change it, elsewhere nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


SCHEMES = {
    "tls": "a tls:// scheduler needs the cluster's certificates, which 'swarmspec campaign' "
           "does not take: reach it over tcp:// (a scheduler started with --protocol tcp, or "
           "an SSH tunnel to it)",
    "ucx": "a ucx:// scheduler needs UCX, which 'swarmspec campaign' does not set up: start "
           "the scheduler with --protocol tcp and give its tcp:// address",
}
"""Why a scheduler address of another protocol than tcp:// is refused, by protocol."""


def _connect(host: str, port: int, timeout: float) -> None:
    """A TCP connection to (host, port) and back, retried while it is refused until
    `timeout` (a scheduler started just before the campaign may not listen yet)."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        try:
            socket.create_connection((host, port), timeout=max(left, 0.1)).close()
            return
        except ConnectionRefusedError:
            if left <= 0:
                raise
            time.sleep(min(0.2, max(left, 0.0)))


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Return when a Dask scheduler answers at `address`; an ExecuteError naming the address
    and what to do otherwise, within about 2 x `timeout` (MAX_SCHEDULER_WAIT)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    timeout = MAX_SCHEDULER_WAIT if timeout is None else timeout
    scheme, location = parse_address(address)
    if scheme != "tcp":
        why = SCHEMES.get(scheme, f"'swarmspec campaign' reaches schedulers over tcp:// only, "
                          f"not {scheme}://")
        raise ExecuteError(f"--scheduler {address}: {why}; e.g. --scheduler tcp://HOST:"
                           f"{DEFAULT_PORT}")
    try:
        host, port = parse_host_port(location, DEFAULT_PORT)
        _connect(host, port, timeout)
    except (OSError, ValueError) as exc:
        raise ExecuteError(f"cannot reach a Dask scheduler at {address} ({exc}); start one "
                           f"with 'dask scheduler' and workers with 'dask worker {address}'"
                           ) from None
    try:
        identity = asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))
    except TimeoutError:
        raise ExecuteError(f"{address} accepts connections but did not answer the Dask "
                           f"handshake within {timeout:g} s: it is not a Dask scheduler (or "
                           f"one too busy to answer); check the address and port (a scheduler "
                           f"listens on {DEFAULT_PORT}, its dashboard on 8787)") from None
    except Exception as exc:  # noqa: BLE001 (whatever a peer of another protocol sends)
        raise ExecuteError(f"{address} answered, but not as a Dask scheduler ("
                           f"{type(exc).__name__}: {str(exc)[:120]}); check the address and "
                           f"port (a scheduler listens on {DEFAULT_PORT}, its dashboard, an "
                           "HTTP server, on 8787)") from None
    kind = identity.get("type") if isinstance(identity, dict) else None
    if kind != "Scheduler":
        raise ExecuteError(f"{address} is a Dask {kind or 'peer'}, not a scheduler; give the "
                           "address the scheduler printed ('Scheduler at: tcp://...')")


async def _identity(address: str, timeout: float) -> Any:
    """The answer of the Dask peer at `address` to `identity`, after the handshake."""
    from distributed.comm.core import connect

    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


Executor = Serial | OnDask
