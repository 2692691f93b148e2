"""The language server: pygls over stdio, each request answered by its feature module.

`transport` reads the frames and answers every request, even one that does not fit.
Documents are synchronised in full (the server's text is exactly the editor's, whatever
characters it holds, so edits it sends back land where they should); `schedule.Scheduler`
analyses each version and publishes its diagnostics.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from lsprotocol import types
from pygls.lsp.server import LanguageServer
from pygls.uris import to_fs_path

from swarmspec import __version__
from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.diagnostics import Diagnostic
from swarmspec.limits import MAX_LSP_HEAVY_REQUESTS
from swarmspec.lsp import actions, checks, completion, hover, navigation, symbols
from swarmspec.lsp.analysis import Analysis
from swarmspec.lsp.convert import Positions, diagnostic
from swarmspec.lsp.schedule import Scheduler
from swarmspec.lsp.transport import SwarmProtocol, serve_stdio
from swarmspec.mission import Mission


class SwarmServer(LanguageServer):
    """The server, with the scheduler and the little it remembers between requests."""

    def __init__(self) -> None:
        super().__init__("swarmspec", __version__,
                         text_document_sync_kind=types.TextDocumentSyncKind.Full,
                         protocol_cls=SwarmProtocol)
        self.scheduler = Scheduler(self._publish, self._log, self._text_of, self._name_of)
        self.heavy = ThreadPoolExecutor(MAX_LSP_HEAVY_REQUESTS, "lsp-heavy")
        """The workers of the requests whose work grows with the map (hover), so that the
        event loop keeps answering the others."""
        self._dfts: tuple[Mission, dfts_mod.Dfts] | None = None
        self._dfts_lock = threading.Lock()
        self._tasks: set[asyncio.Task[Any]] = set()

    # --- documents ----------------------------------------------------------------------

    def _text_of(self, uri: str) -> tuple[str, int | None] | None:
        doc = self.workspace.text_documents.get(uri)
        return None if doc is None else (doc.source, doc.version)

    def _name_of(self, uri: str) -> str:
        """The file name diagnostics carry: the path, as `lint` would be given it."""
        return to_fs_path(uri) or uri

    def positions(self, analysis: Analysis) -> Positions:
        return Positions(analysis.uri, analysis.source.lines, self.workspace.position_codec)

    def spawn(self, work: Any) -> None:
        """Run a coroutine in the background, keeping a reference until it is done."""
        task = asyncio.ensure_future(work)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def analysis(self, uri: str) -> Analysis | None:
        """The analysis of the document as it is now (made now if it is not there yet)."""
        return self.scheduler.current(uri) or await self.scheduler.analyse(uri)

    def dfts_of(self, mission: Mission) -> dfts_mod.Dfts:
        """The geometric transition system (for hover), kept for the last mission asked
        (and built once when hovers on several workers ask for it at the same time)."""
        with self._dfts_lock:
            if self._dfts is None or self._dfts[0] is not mission:
                self._dfts = (mission, dfts_mod.build(mission))
            return self._dfts[1]

    def stale_mission(self, uri: str) -> Mission | None:
        return self.scheduler.last_mission.get(uri)

    # --- what goes to the client --------------------------------------------------------

    def _publish(self, analysis: Analysis, found: tuple[Diagnostic, ...]) -> None:
        at = self.positions(analysis)
        out = []
        for d in found:
            converted = diagnostic(d, at)
            if d.code == checks.UNREALIZABLE:
                converted.source = checks.CHECK_SOURCE
            out.append(converted)
        self.text_document_publish_diagnostics(types.PublishDiagnosticsParams(
            uri=analysis.uri, version=analysis.version, diagnostics=out))

    def _log(self, message: str) -> None:
        self.window_log_message(types.LogMessageParams(types.MessageType.Info, message))


SERVER = SwarmServer()


@SERVER.feature(types.TEXT_DOCUMENT_DID_OPEN)
async def did_open(ls: SwarmServer, params: types.DidOpenTextDocumentParams) -> None:
    uri = params.text_document.uri
    await ls.scheduler.changed(uri)
    ls.spawn(ls.scheduler.saved_or_opened(uri))


@SERVER.feature(types.TEXT_DOCUMENT_DID_CHANGE)
async def did_change(ls: SwarmServer, params: types.DidChangeTextDocumentParams) -> None:
    await ls.scheduler.changed(params.text_document.uri)


@SERVER.feature(types.TEXT_DOCUMENT_DID_SAVE)
async def did_save(ls: SwarmServer, params: types.DidSaveTextDocumentParams) -> None:
    ls.spawn(ls.scheduler.saved_or_opened(params.text_document.uri))


@SERVER.feature(types.TEXT_DOCUMENT_DID_CLOSE)
def did_close(ls: SwarmServer, params: types.DidCloseTextDocumentParams) -> None:
    uri = params.text_document.uri
    ls.scheduler.closed(uri)
    ls.text_document_publish_diagnostics(types.PublishDiagnosticsParams(uri=uri, diagnostics=[]))


@SERVER.feature(types.SHUTDOWN)
def shutdown(ls: SwarmServer, params: None) -> None:
    ls.scheduler.save_checks.cancel_all()


# --- requests -----------------------------------------------------------------------------

Located = Callable[[SwarmServer, Analysis, Positions, int, int, Any], Any]


def at_position(feature: str, options: Any = None, *,
                heavy: bool = False) -> Callable[[Located], Located]:
    """Register a request about a place in a document: the function gets the document's
    current analysis, its positions and the place as a 1-based line and column. A `heavy`
    one runs on the server's `heavy` workers: the loop answers other requests meanwhile, and
    a `$/cancelRequest` answers it at once (pygls cancels the task that waits for it)."""

    def register(answer: Located) -> Located:
        async def handler(ls: SwarmServer, params: Any) -> Any:
            analysis = await ls.analysis(params.text_document.uri)
            if analysis is None:
                return None
            at = ls.positions(analysis)
            line, column = at.point(params.position)
            if heavy:
                return await asyncio.get_running_loop().run_in_executor(
                    ls.heavy, answer, ls, analysis, at, line, column, params)
            return answer(ls, analysis, at, line, column, params)

        SERVER.feature(feature, options)(handler)
        return answer

    return register


@at_position(types.TEXT_DOCUMENT_HOVER, heavy=True)
def on_hover(ls: SwarmServer, analysis: Analysis, at: Positions, line: int, column: int,
             params: types.HoverParams) -> types.Hover | None:
    return hover.hover(analysis, ls.stale_mission(analysis.uri), ls.dfts_of, line, column, at)


@at_position(types.TEXT_DOCUMENT_DEFINITION)
def on_definition(ls: SwarmServer, analysis: Analysis, at: Positions, line: int, column: int,
                  params: types.DefinitionParams) -> types.Location | None:
    return navigation.definition(analysis, line, column, at)


@at_position(types.TEXT_DOCUMENT_REFERENCES)
def on_references(ls: SwarmServer, analysis: Analysis, at: Positions, line: int, column: int,
                  params: types.ReferenceParams) -> list[types.Location]:
    return navigation.references(analysis, line, column, at,
                                 params.context.include_declaration)


@at_position(types.TEXT_DOCUMENT_PREPARE_RENAME)
def on_prepare_rename(ls: SwarmServer, analysis: Analysis, at: Positions, line: int,
                      column: int, params: types.PrepareRenameParams
                      ) -> types.PrepareRenamePlaceholder | None:
    return navigation.prepare_rename(analysis, line, column, at)


@at_position(types.TEXT_DOCUMENT_RENAME)
def on_rename(ls: SwarmServer, analysis: Analysis, at: Positions, line: int, column: int,
              params: types.RenameParams) -> types.WorkspaceEdit | None:
    return navigation.rename(analysis, line, column, params.new_name, at)


@at_position(types.TEXT_DOCUMENT_COMPLETION,
             types.CompletionOptions(trigger_characters=[" ", "(", "!"]))
def on_completion(ls: SwarmServer, analysis: Analysis, at: Positions, line: int, column: int,
                  params: types.CompletionParams) -> types.CompletionList:
    last = ls.scheduler.last_parsed.get(analysis.uri)
    names = completion.names_index(analysis, line) or (last.index if last else None)
    return types.CompletionList(is_incomplete=False, items=completion.complete(
        names, analysis.source.lines, line, column))


@SERVER.feature(types.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
async def on_symbols(ls: SwarmServer,
                     params: types.DocumentSymbolParams) -> list[types.DocumentSymbol] | None:
    analysis = await ls.analysis(params.text_document.uri)
    if analysis is None or analysis.tree is None:
        return None
    return symbols.outline(analysis.tree, ls.positions(analysis))


@SERVER.feature(types.TEXT_DOCUMENT_FORMATTING)
async def on_formatting(ls: SwarmServer, params: types.DocumentFormattingParams
                        ) -> list[types.TextEdit] | None:
    analysis = await ls.analysis(params.text_document.uri)
    if analysis is None:
        return None
    return actions.formatting(analysis, ls.positions(analysis))


@SERVER.feature(types.TEXT_DOCUMENT_CODE_ACTION, types.CodeActionOptions(
    code_action_kinds=[types.CodeActionKind.QuickFix]))
async def on_code_action(ls: SwarmServer,
                         params: types.CodeActionParams) -> list[types.CodeAction] | None:
    analysis = await ls.analysis(params.text_document.uri)
    if analysis is None:
        return None
    at = ls.positions(analysis)
    return actions.quick_fixes(analysis, at.point(params.range.start),
                               at.point(params.range.end), at)


def serve() -> int:
    """Serve over stdin/stdout until the client says exit; the process's exit code (1 for an
    `exit` without `shutdown` first, as the specification asks)."""
    logging.basicConfig(level=logging.WARNING)
    try:
        return serve_stdio(SERVER)
    finally:
        SERVER.scheduler.close()
        SERVER.heavy.shutdown(wait=False, cancel_futures=True)
