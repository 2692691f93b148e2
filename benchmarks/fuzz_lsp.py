"""JSON-RPC fuzzer for `swarmspec lsp`: a seeded stream of valid and malformed messages to the
real server over stdio; checks that every request is answered and measures the latencies and
the server's peak memory.

    python benchmarks/fuzz_lsp.py                       # 10,000 messages, seed 0, ~2 min
    python benchmarks/fuzz_lsp.py --messages 2000 --seed 7
    python benchmarks/fuzz_lsp.py --json benchmarks/results/fuzz_lsp.json

The messages go in batches of 1 to 20 (fast typing); after each batch the fuzzer waits
until every request of the batch is answered and the diagnostics of each document's newest
version are published (an overtaken version is skipped by design, so only the newest is
waited for), at most `--timeout` seconds. Valid messages: didOpen (the shipped specs, mutated
ones, a 100 x 100 map), didChange (the text mutated, or restored), didSave, didClose, hover,
completion, definition, references, documentSymbol, formatting, codeAction, prepareRename,
rename, and $/cancelRequest of the request just sent. Malformed ones: frames that cannot
be read (a body shorter than its Content-Length, a length that is not a number, negative or
over the limit, a line that is not a header, no Content-Length, a body that is not JSON),
JSON values that are not messages, ids of the wrong type, parameters of the wrong types,
positions out of range, unknown methods. Each malformed frame is followed by a valid
request in the same write, so that a server which loses its footing after one fails to
answer it.

Expected, for every request with an id: exactly one answer; a result for a valid request
(out-of-range positions included), -32602 for parameters that do not fit, -32601 for an
unknown method, -32800 or a result for a cancelled one. Any other error (-32603 in
particular) or a missing answer is a failure; so is a traceback on the server's stderr.

Prints a table and writes JSON to --json (by default a file in the temporary folder, never
the source tree). Exit code 0 when every request was answered as expected.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import fuzz_inputs  # noqa: E402
from lsp import mission as large_mission  # noqa: E402  (benchmarks/lsp.py)

from swarmspec.lsp.framing import Body, Framer  # noqa: E402

SERVER = [str(Path(sys.executable).with_name("swarmspec")), "lsp", "--stdio"]
BATCH = (1, 20)
"""Messages per batch, drawn uniformly."""
LARGE_SIZE = 100
"""The side of the generated map opened now and then."""

Message = dict[str, Any]

POSITIONED = ("textDocument/hover", "textDocument/completion", "textDocument/definition",
              "textDocument/references", "textDocument/prepareRename", "textDocument/rename")
WHOLE = ("textDocument/documentSymbol", "textDocument/formatting", "textDocument/codeAction")
MIX = (("didChange", 0.22), ("request", 0.40), ("didOpen", 0.05), ("didSave", 0.04),
       ("didClose", 0.03), ("cancel", 0.03), ("bad frame", 0.06), ("not a message", 0.03),
       ("bad id", 0.02), ("wrong params", 0.05), ("far position", 0.04),
       ("unknown method", 0.03))
"""The kinds of message and how often each is drawn."""


def frame(message: Any) -> bytes:
    body = json.dumps(message).encode()
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def bad_frame(rng: random.Random) -> bytes:
    """A frame the server cannot read (it answers ParseError and reads on)."""
    body = json.dumps({"jsonrpc": "2.0", "method": "$/nothing", "params": {}}).encode()
    return rng.choice([
        b"Content-Length: %d\r\n\r\n" % (len(body) + rng.randint(1, 200)) + body,
        b"Content-Length: abc\r\n\r\n" + body,
        b"Content-Length: -%d\r\n\r\n" % rng.randint(1, 99) + body,
        b"Content-Length: 5000000000\r\n\r\n" + body,
        b"Hello there\r\n\r\n" + body,
        b"Content-Type: text/plain\r\n\r\n" + body,
        b"Content-Length: 9\r\n\r\n{jsonrpc}",
        b"Content-Length: %d\r\n\r\n" % len(body) + body[:-3] + b"]]]",
    ])


@dataclass
class Document:
    uri: str
    text: str
    version: int = 1


@dataclass
class Expected:
    """A request sent: what answers are right, and when it went."""

    kind: str
    method: str
    sent: float
    ok: frozenset[int | None]
    """The error codes that are right (None: a result)."""


@dataclass
class Replies:
    """What the server wrote, noted by a reader thread as it arrives."""

    answers: dict[int | str | None, list[tuple[float, Message]]] = field(default_factory=dict)
    published: dict[tuple[str, int], float] = field(default_factory=dict)
    refusals: int = 0
    """Answers with a null id (to frames or messages whose id could not be read)."""
    lock: threading.Condition = field(default_factory=threading.Condition)

    def read(self, fd: int) -> None:
        framer = Framer(limit=2**31)
        while data := os.read(fd, 1 << 16):
            now = time.perf_counter()
            with self.lock:
                for found in framer.feed(data):
                    if isinstance(found, Body) and isinstance(found.value, dict):
                        self._note(found.value, now)
                self.lock.notify_all()
        with self.lock:
            self.lock.notify_all()

    def wait(self, ids: set[int | str], versions: set[tuple[str, int]],
             timeout: float) -> None:
        """Until those requests are answered and those versions' diagnostics published (or
        `timeout` seconds pass: what is missing is counted afterwards)."""
        deadline = time.perf_counter() + timeout
        with self.lock:
            while not (ids <= self.answers.keys() and versions <= self.published.keys()):
                left = deadline - time.perf_counter()
                if left <= 0:
                    return
                self.lock.wait(left)

    def _note(self, message: Message, now: float) -> None:
        params = message.get("params") or {}
        if message.get("method") == "textDocument/publishDiagnostics":
            if isinstance(params.get("version"), int):
                self.published.setdefault((params["uri"], params["version"]), now)
        elif "method" not in message:
            if message.get("id") is None:
                self.refusals += 1
            self.answers.setdefault(message.get("id"), []).append((now, message))


class Fuzzer:
    """The seeded stream of messages and what each should get back."""

    def __init__(self, rng: random.Random, folder: Path) -> None:
        self.rng = rng
        self.folder = folder
        self.docs: dict[str, Document] = {}
        self.expected: dict[int | str, Expected] = {}
        self.fresh: list[int] = []
        """The requests of the batch being made."""
        self.sent = Counter[str]()
        self.frames = 0
        self._next_id = 0
        self._next_doc = 0

    def batch(self, size: int) -> tuple[bytes, dict[str, int]]:
        """The bytes of `size` messages and the newest version of each document they changed
        (the requests among them are in `fresh`)."""
        out: list[bytes] = []
        changed: dict[str, int] = {}
        self.fresh = []
        kinds, weights = zip(*MIX, strict=True)
        while len(out) < size:
            kind = self.rng.choices(kinds, weights)[0] if self.docs else "didOpen"
            out.append(self.message(kind, changed))
            self.sent[kind] += 1
        self.frames += len(out)
        return b"".join(out), changed

    def message(self, kind: str, changed: dict[str, int]) -> bytes:
        """One message of that kind (for a malformed one, followed by a valid request)."""
        rng = self.rng
        if kind == "didOpen":
            doc = self._open()
            changed[doc.uri] = doc.version
            return frame(notify("textDocument/didOpen", {"textDocument": {
                "uri": doc.uri, "languageId": "swarm", "version": 1, "text": doc.text}}))
        doc = self.docs[rng.choice(sorted(self.docs))]
        if kind == "didChange":
            doc.version += 1
            doc.text = (fuzz_inputs.mutate(rng, doc.text, rng.randint(1, 3))
                        if rng.random() < 0.8 else rng.choice(fuzz_inputs.SPEC_TEXTS))
            changed[doc.uri] = doc.version
            return frame(notify("textDocument/didChange", {
                "textDocument": {"uri": doc.uri, "version": doc.version},
                "contentChanges": [{"text": doc.text}]}))
        if kind == "didSave":
            return frame(notify("textDocument/didSave", {"textDocument": {"uri": doc.uri}}))
        if kind == "didClose":
            del self.docs[doc.uri]
            changed.pop(doc.uri, None)
            return frame(notify("textDocument/didClose", {"textDocument": {"uri": doc.uri}}))
        if kind == "request":
            return self._request(doc, kind)
        if kind == "cancel":
            msg_id = self._id()
            request = self.valid(doc, "textDocument/hover", msg_id, kind, {None, -32800})
            return frame(request) + frame(notify("$/cancelRequest", {"id": msg_id}))
        if kind == "far position":
            method = rng.choice(POSITIONED)
            line = rng.choice([len(doc.text.split("\n")) + rng.randint(0, 3), 10**6, 2**31 - 1])
            return frame(self.valid(doc, method, self._id(), kind, {None},
                                    {"line": line, "character": rng.choice([0, 10**6])}))
        if kind == "wrong params":
            method = rng.choice(POSITIONED)
            position = rng.choice([{"line": "x", "character": 0}, "x", {"line": -1,
                                   "character": 0}, {"line": 0, "character": 2**40}, None])
            msg_id = self._id()
            self._expect(msg_id, kind, method, {-32602})
            return frame({"jsonrpc": "2.0", "id": msg_id, "method": method, "params": {
                "textDocument": {"uri": doc.uri}, "position": position}})
        if kind == "unknown method":
            msg_id = self._id()
            self._expect(msg_id, kind, "$/unknown", {-32601})
            return frame({"jsonrpc": "2.0", "id": msg_id, "method": f"swarm/{rng.random()}",
                          "params": {}}) + frame(notify("swarm/unknown", {}))
        malformed = {"bad frame": lambda: bad_frame(rng),
                     "not a message": lambda: frame(rng.choice([[1, 2], "text", 3, None, {}])),
                     "bad id": lambda: frame({"jsonrpc": "2.0", "id": rng.choice(
                         [1.5, [1], {"a": 1}, True]), "method": "textDocument/hover"})}[kind]
        return malformed() + self._request(doc, "after " + kind)

    def _open(self) -> Document:
        """A new document: a shipped spec, a mutated one, or now and then a large map."""
        rng = self.rng
        self._next_doc += 1
        roll = rng.random()
        text = (large_mission(LARGE_SIZE, seed=self._next_doc) if roll < 0.05
                else rng.choice(fuzz_inputs.SPEC_TEXTS) if roll < 0.6
                else fuzz_inputs.mutated_spec(rng))
        doc = Document((self.folder / f"doc{self._next_doc}.swarm").as_uri(), text)
        self.docs[doc.uri] = doc
        return doc

    def _request(self, doc: Document, kind: str) -> bytes:
        method = self.rng.choice(POSITIONED + WHOLE)
        return frame(self.valid(doc, method, self._id(), kind, {None}))

    def valid(self, doc: Document, method: str, msg_id: int, kind: str, ok: set[int | None],
              position: dict[str, int] | None = None) -> Message:
        """A well-formed request about `doc` (at a random place in it, unless told)."""
        rng = self.rng
        lines = doc.text.split("\n")
        line = rng.randrange(len(lines))
        place = position or {"line": line, "character": rng.randint(0, len(lines[line]) + 2)}
        params: Message = {"textDocument": {"uri": doc.uri}}
        if method in POSITIONED:
            params["position"] = place
        if method == "textDocument/references":
            params["context"] = {"includeDeclaration": rng.random() < 0.5}
        elif method == "textDocument/rename":
            params["newName"] = rng.choice(["renamed", "x1", "goal2"])
        elif method == "textDocument/formatting":
            params["options"] = {"tabSize": 2, "insertSpaces": True}
        elif method == "textDocument/codeAction":
            params["range"] = {"start": place, "end": place}
            params["context"] = {"diagnostics": []}
        self._expect(msg_id, kind, method, ok)
        return {"jsonrpc": "2.0", "id": msg_id, "method": method, "params": params}

    def _expect(self, msg_id: int, kind: str, method: str, ok: set[int | None]) -> None:
        self.expected[msg_id] = Expected(kind, method, 0.0, frozenset(ok))
        self.fresh.append(msg_id)

    def _id(self) -> int:
        self._next_id += 1
        return self._next_id


def notify(method: str, params: Any) -> Message:
    return {"jsonrpc": "2.0", "method": method, "params": params}


def peak_rss_mb(pid: int) -> float | None:
    """The process's peak resident memory so far (Linux's VmHWM), None elsewhere."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return None


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * len(ordered)) - 1))] if ordered else 0.0


def run(args: argparse.Namespace) -> dict[str, Any]:
    rng = random.Random(args.seed)
    stderr = tempfile.TemporaryFile()
    server = subprocess.Popen(SERVER, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=stderr)
    assert server.stdin is not None and server.stdout is not None
    replies = Replies()
    reader = threading.Thread(target=replies.read, args=(server.stdout.fileno(),), daemon=True)
    reader.start()
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        fuzzer = Fuzzer(rng, Path(folder))
        write(server, frame({"jsonrpc": "2.0", "id": "init", "method": "initialize",
                             "params": {"processId": None, "rootUri": None,
                                        "capabilities": {}}}) + frame(notify("initialized", {})))
        replies.wait({"init"}, set(), args.timeout)
        diagnostics: list[float] = []
        missing_diagnostics = 0
        while fuzzer.frames < args.messages:
            data, changed = fuzzer.batch(min(rng.randint(*BATCH), args.messages - fuzzer.frames))
            sent = time.perf_counter()
            for msg_id in fuzzer.fresh:
                fuzzer.expected[msg_id].sent = sent
            write(server, data)
            wanted = set(fuzzer.fresh)
            keys = set(changed.items())
            replies.wait(wanted, keys, args.timeout)
            with replies.lock:
                for key in keys:
                    if key in replies.published:
                        diagnostics.append(replies.published[key] - sent)
                    else:
                        missing_diagnostics += 1
        rss = peak_rss_mb(server.pid)
        write(server, frame({"jsonrpc": "2.0", "id": "down", "method": "shutdown"})
              + frame(notify("exit", None)))
        try:
            exit_code: int | None = server.wait(args.timeout)
        except subprocess.TimeoutExpired:
            server.kill()
            exit_code = None
    wall = time.perf_counter() - started
    reader.join(5)
    if rss is None:  # not Linux: the largest waited-for child, the server
        scale = 1 if sys.platform == "darwin" else 1024
        rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * scale / 2**20
    stderr.seek(0)
    log = stderr.read().decode("utf-8", "replace")
    first = log.find("Traceback (most recent")
    return report(args, fuzzer, replies, diagnostics, missing_diagnostics, rss, exit_code,
                  log.count("Traceback (most recent"), wall) | {
        "first_traceback": log[max(first - 300, 0):first + 3000] if first >= 0 else None}


def write(server: subprocess.Popen[bytes], data: bytes) -> None:
    assert server.stdin is not None
    server.stdin.write(data)
    server.stdin.flush()


def report(args: argparse.Namespace, fuzzer: Fuzzer, replies: Replies,
           diagnostics: list[float], missing_diagnostics: int, rss: float | None,
           exit_code: int | None, tracebacks: int, wall: float) -> dict[str, Any]:
    latencies: list[float] = []
    unanswered, wrong, twice = [], [], 0
    codes = Counter[str]()
    for msg_id, expected in fuzzer.expected.items():
        answers = replies.answers.get(msg_id, [])
        if not answers:
            unanswered.append({"id": msg_id, "kind": expected.kind, "method": expected.method})
            continue
        twice += len(answers) > 1
        arrived, answer = answers[0]
        latencies.append(arrived - expected.sent)
        code = answer["error"]["code"] if "error" in answer else None
        codes["result" if code is None else str(code)] += 1
        if code not in expected.ok:
            wrong.append({"id": msg_id, "kind": expected.kind, "method": expected.method,
                          "answer": answer.get("error")})
    requests = len(fuzzer.expected)
    ms = [1e3 * x for x in latencies]
    diag_ms = [1e3 * x for x in diagnostics]
    ok = not unanswered and not wrong and not twice and not tracebacks and exit_code == 0
    return {
        "benchmark": "lsp JSON-RPC fuzzer", "seed": args.seed, "messages": fuzzer.frames,
        "kinds": dict(fuzzer.sent), "requests": requests,
        "answered": requests - len(unanswered),
        "answered_pct": 100.0 * (requests - len(unanswered)) / max(requests, 1),
        "answered_as_expected": requests - len(unanswered) - len(wrong),
        "answered_twice": twice, "answers_by_code": dict(codes),
        "null_id_refusals": replies.refusals,
        "request_ms": {"p50": statistics.median(ms) if ms else 0.0,
                       "p99": percentile(ms, 0.99), "max": max(ms, default=0.0)},
        "diagnostics_ms": {"samples": len(diag_ms),
                           "p50": statistics.median(diag_ms) if diag_ms else 0.0,
                           "p99": percentile(diag_ms, 0.99), "max": max(diag_ms, default=0.0),
                           "missing": missing_diagnostics},
        "server_peak_rss_mb": rss, "server_exit_code": exit_code,
        "server_tracebacks": tracebacks, "wall_s": wall,
        "unanswered": unanswered[:20], "wrong": wrong[:20], "pass": ok,
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "load": os.getloadavg()},
    }


def table(result: dict[str, Any]) -> str:
    req, diag = result["request_ms"], result["diagnostics_ms"]
    rss = result["server_peak_rss_mb"]
    rows = [
        ("messages", f"{result['messages']:,} (seed {result['seed']})"),
        ("requests", f"{result['requests']:,}"),
        ("answered", f"{result['answered']:,} ({result['answered_pct']:.2f} %), "
                     f"{result['answered_as_expected']:,} as expected, "
                     f"{result['answered_twice']} twice"),
        ("answers by code", ", ".join(f"{k} {v}" for k, v in
                                      sorted(result["answers_by_code"].items()))),
        ("refusals with id null", f"{result['null_id_refusals']:,}"),
        ("request latency ms", f"p50 {req['p50']:.1f}  p99 {req['p99']:.1f}  "
                               f"max {req['max']:.1f}"),
        ("diagnostics latency ms", f"p50 {diag['p50']:.1f}  p99 {diag['p99']:.1f}  "
                                   f"max {diag['max']:.1f}  ({diag['samples']:,} versions, "
                                   f"{diag['missing']} missing)"),
        ("server peak RSS", "unknown" if rss is None else f"{rss:.0f} MB"),
        ("server exit code", str(result["server_exit_code"])),
        ("server tracebacks", str(result["server_tracebacks"])),
        ("wall time", f"{result['wall_s']:.0f} s"),
        ("verdict", "PASS" if result["pass"] else "FAIL"),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:{width}}  {value}" for name, value in rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--messages", type=int, default=10_000)
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="seconds each batch may take to be answered")
    parser.add_argument("--json", type=Path,
                        default=Path(tempfile.gettempdir()) / "swarmspec-fuzz_lsp.json",
                        help="where the results go (default: %(default)s)")
    args = parser.parse_args()
    result = run(args)
    print(table(result))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")
    return 0 if result["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
