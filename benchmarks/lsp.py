"""Diagnostics as you type: how long after a change `swarmspec lsp` publishes them.

Drives the real server (`swarmspec lsp`, over stdio, with pygls's own client) on a generated
100 x 100 mission (10,000 map cells, ~10 % obstacles) and times each change, from the moment
the client sends `textDocument/didChange` (the whole text: the server synchronises in full)
to the moment it receives `textDocument/publishDiagnostics` for that version:

  * typing   - edits one at a time, alternating a valid one with one that makes an error
               (an unknown region: the resolver's did-you-mean search runs too);
  * burst    - ten edits 20 ms apart (fast typing), timed from the last one;
  * checking - an edit 0.8 s after a save, while the save-time checks (abstraction and
               synthesis, ~3 s here) run in their own process: the edit must not wait for
               them (it stops them: their outcome would be for a text that is gone).

Side by side, the baselines a plugin without a server would pay per change: the command
line (`swarmspec lint --format json FILE`, a new process each time) and the front end alone
in-process (`frontend.analyse`, what the server runs per change).

    python benchmarks/lsp.py            # ~1 min
    python benchmarks/lsp.py --quick    # fewer edits

Prints a table and writes benchmarks/results/lsp.json. Target: every diagnostics update
within 100 ms of its change (p95 and max are reported; PASS is on the p95 of each series).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from lsprotocol import types
from pygls.lsp.client import LanguageClient

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from swarmspec import frontend  # noqa: E402
from swarmspec.source import SourceFile  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "lsp.json"
SWARMSPEC = str(Path(sys.executable).with_name("swarmspec"))
TARGET_MS = 100.0
SIZE = 100


def mission(n: int = SIZE, seed: int = 0) -> str:
    """An n x n mission: home and goal in opposite corners, ~10 % obstacles, a battery."""
    rng = random.Random(seed)
    rows = []
    for r in reversed(range(n)):
        glyphs = ["H" if (c, r) == (0, 0) else "G" if (c, r) == (n - 1, n - 1)
                  else "#" if rng.random() < 0.1 and c % 10 else "." for c in range(n)]
        rows.append("  " + " ".join(glyphs))
    return "\n".join([
        "mission big", f"workspace {n} x {n} cell 1.0", "map", *rows, "end",
        "legend", "  H = home", "  G = goal", "end",
        "region zone = rect (10,10) .. (40,40)",
        "swarm", "  robots 3", "  radius 0.05", "  separation 0.3", "  max_speed 5.0", "end",
        "formation horizon  = (-0.35, 0) (0, 0) (0.35, 0)",
        "formation vertical = (0, -0.35) (0, 0) (0, 0.35)",
        "input battery : bool = true", "start home vertical",
        "assume always (!battery & home -> next battery)",
        "guarantee always eventually (goal & horizon)",
        "guarantee always eventually battery",
        "guarantee always eventually zone", ""])


def edit(text: str, k: int) -> str:
    """The k-th edit: the last guarantee names another region, or a misspelt one."""
    target = ["goal", "gaol", "home", "hmoe", "zone", "zoen"][k % 6]
    return text.replace("guarantee always eventually zone", f"guarantee always eventually "
                                                             f"{target}")


class Timed(LanguageClient):
    """A client that notes when the diagnostics of each version arrive."""

    def __init__(self) -> None:
        super().__init__("swarmspec-benchmark", "1")
        self.arrived: dict[int, float] = {}
        self.codes: dict[int, list[str]] = {}
        self.event = asyncio.Event()

        @self.feature(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        def published(client: Timed, params: types.PublishDiagnosticsParams) -> None:
            if params.version is not None:
                client.arrived.setdefault(params.version, time.perf_counter())
                client.codes[params.version] = [str(d.code) for d in params.diagnostics]
                client.event.set()

    async def until(self, version: int, *, code: str | None = None) -> float:
        while version not in self.arrived or (code and code not in self.codes[version]):
            self.event.clear()
            await asyncio.wait_for(self.event.wait(), 120)
        return self.arrived[version]


def change(client: Timed, uri: str, text: str, version: int) -> float:
    sent = time.perf_counter()
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=version),
        [types.TextDocumentContentChangeWholeDocument(text=text)]))
    return sent


def stats(ms: list[float]) -> dict[str, float]:
    ordered = sorted(ms)
    return {"median_ms": statistics.median(ordered),
            "p95_ms": ordered[max(0, round(0.95 * len(ordered)) - 1)],
            "max_ms": ordered[-1], "samples": len(ordered)}


async def drive(path: Path, text: str, edits: int) -> dict[str, list[float]]:
    client = Timed()
    await client.start_io(SWARMSPEC, "lsp")
    await client.initialize_async(types.InitializeParams(capabilities=types.ClientCapabilities()))
    client.initialized(types.InitializedParams())
    uri = path.as_uri()
    version = 1
    t0 = time.perf_counter()
    client.text_document_did_open(types.DidOpenTextDocumentParams(
        types.TextDocumentItem(uri=uri, language_id="swarm", version=version, text=text)))
    series: dict[str, list[float]] = {"open": [(await client.until(version) - t0) * 1e3],
                                      "typing": [], "burst": [], "checking": []}
    for k in range(edits):
        version += 1
        sent = change(client, uri, edit(text, k), version)
        series["typing"].append((await client.until(version) - sent) * 1e3)
        await asyncio.sleep(0.05)
    for _ in range(max(2, edits // 10)):
        for k in range(10):
            version += 1
            sent = change(client, uri, edit(text, k), version)
            await asyncio.sleep(0.02)
        series["burst"].append((await client.until(version) - sent) * 1e3)
        await asyncio.sleep(0.2)
    for k in range(max(5, edits // 4)):
        version += 1
        change(client, uri, text, version)
        await client.until(version)
        client.text_document_did_save(types.DidSaveTextDocumentParams(
            types.TextDocumentIdentifier(uri)))
        await asyncio.sleep(0.8)  # the save-time checks are running now (~3 s)
        version += 1
        sent = change(client, uri, edit(text, k), version)  # ...and this edit stops them
        series["checking"].append((await client.until(version) - sent) * 1e3)
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    return series


def baselines(path: Path, text: str, runs: int) -> dict[str, list[float]]:
    cli, front = [], []
    env = {**os.environ, "SWARMSPEC_HOME": tempfile.mkdtemp()}
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run([SWARMSPEC, "lint", "--format", "json", str(path)], env=env,
                       capture_output=True, check=False)
        cli.append((time.perf_counter() - t0) * 1e3)
    for k in range(runs * 4):
        source = SourceFile(str(path), edit(text, k))
        t0 = time.perf_counter()
        frontend.analyse(source)
        front.append((time.perf_counter() - t0) * 1e3)
    return {"lint command (new process)": cli, "front end in-process": front}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    edits = 20 if args.quick else 60
    text = mission()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.swarm"
        path.write_text(text, encoding="utf-8")
        os.environ.setdefault("SWARMSPEC_HOME", str(Path(tmp) / "home"))
        series = asyncio.run(drive(path, text, edits))
        base = baselines(path, text, 5 if args.quick else 10)
    rows = {**{f"lsp {k}": stats(v) for k, v in series.items()},
            **{k: stats(v) for k, v in base.items()}}
    print(f"diagnostics latency, {SIZE} x {SIZE} mission ({len(text):,} characters), ms")
    print(f"{'series':32} {'median':>8} {'p95':>8} {'max':>8} {'n':>4}")
    for name, row in rows.items():
        print(f"{name:32} {row['median_ms']:8.1f} {row['p95_ms']:8.1f} {row['max_ms']:8.1f} "
              f"{row['samples']:4d}")
    verdicts = {k: rows[f"lsp {k}"]["p95_ms"] <= TARGET_MS for k in ("typing", "burst",
                                                                      "checking")}
    for name, ok in verdicts.items():
        print(f"{'PASS' if ok else 'FAIL'}: lsp {name} p95 <= {TARGET_MS:g} ms")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    document: dict[str, Any] = {
        "benchmark": "lsp diagnostics latency", "quick": args.quick, "size": SIZE,
        "characters": len(text), "target_ms": TARGET_MS,
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "load": os.getloadavg()},
        "rows": rows, "pass": verdicts}
    RESULTS.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    return 0 if all(verdicts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
