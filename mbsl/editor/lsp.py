"""``mbslc lsp``: the MBSL language server, over standard input and output (pygls).

- diagnostics: the compiler's errors and warnings, at the exact ranges of their spans, with
  their notes as related information; published on open and on every change. The fast
  compile (:func:`mbsl.editor.analysis.analyze`, stopping before the rank pass) runs first;
  once the typing pauses, the rest of the pipeline adds the rank pass's warnings;
- hover on a name: what it is (constant and value, angle and its cosine/sine variables,
  variable and range, body, point with body and coordinates, joint with kind and bodies,
  generated variables with the statement they come from, quantities such as ``P.x``);
- go to definition, document symbols (the outline), formatting (``mbslc fmt``),
  completion of keywords, built-ins and declared names.

The compilations run in one worker thread, so the server keeps answering while one runs;
a result for a version of the document that has since changed is dropped.
"""

from __future__ import annotations

import asyncio
import os
import re
from concurrent.futures import ThreadPoolExecutor
from typing import Optional
from urllib.parse import unquote, urlparse

from lsprotocol import types as T
from pygls.lsp.server import LanguageServer
from pygls.workspace import ServerTextPosition, ServerTextRange

from .. import __version__
from ..errors import Diagnostic, MbslError, Span
from .analysis import Analysis, analyze, completions, finish
from .fmt import format_text

#: seconds without a change before the whole pipeline runs (the rank pass's warnings)
FULL_CHECK_DELAY = float(os.environ.get("MBSL_LSP_FULL_DELAY", "0.6"))
#: seconds between a change and its fast compile (a burst of keystrokes compiles once)
DEBOUNCE = float(os.environ.get("MBSL_LSP_DEBOUNCE", "0.1"))

_SYMBOL_KINDS = {
    "constant": T.SymbolKind.Constant, "angle": T.SymbolKind.Variable,
    "variable": T.SymbolKind.Variable, "body": T.SymbolKind.Struct,
    "point": T.SymbolKind.Field, "joint": T.SymbolKind.Interface,
    "limit": T.SymbolKind.Event,
}
_COMPLETION_KINDS = {
    "keyword": T.CompletionItemKind.Keyword, "function": T.CompletionItemKind.Function,
    "constant": T.CompletionItemKind.Constant, "angle": T.CompletionItemKind.Variable,
    "variable": T.CompletionItemKind.Variable, "generated": T.CompletionItemKind.Variable,
    "body": T.CompletionItemKind.Struct, "point": T.CompletionItemKind.Field,
    "joint": T.CompletionItemKind.Interface, "limit": T.CompletionItemKind.Event,
}


def _path(uri: str) -> str:
    parsed = urlparse(uri)
    if parsed.scheme == "file":
        return os.path.basename(unquote(parsed.path)) or uri
    return uri


_LINE = re.compile(r"[^\r\n]*(?:\r\n|\r|\n)|[^\r\n]+\Z")


def lines_with_ends(text: str) -> list[str]:
    """The lines of text with their line ends, split where mbsl.errors.source_lines does."""
    return _LINE.findall(text)


class MbslServer(LanguageServer):
    def __init__(self):
        super().__init__("mbslc", __version__,
                         text_document_sync_kind=T.TextDocumentSyncKind.Incremental)
        self.analyses: dict[str, tuple[int, Analysis]] = {}
        self.last_good: dict[str, Analysis] = {}  # the last analysis that parsed, for completion
        self.tasks: dict[str, asyncio.Task] = {}
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mbsl-check")

    # -- positions -------------------------------------------------------------
    def to_range(self, text: str, span: Optional[Span], codec=None) -> T.Range:
        """A span as an LSP range: lines counted as the compiler counts them (\\n, \\r\\n,
        \\r; not U+2028, \\x85, \\x0c, which str.splitlines() would split at)."""
        lines = lines_with_ends(text) or [""]
        if span is None:
            return T.Range(T.Position(0, 0), T.Position(0, 0))

        def clamp(line: int, col: int) -> ServerTextPosition:
            row = min(max(line - 1, 0), len(lines))
            width = len(lines[row].rstrip("\r\n")) if row < len(lines) else 0
            return ServerTextPosition(row, min(max(col - 1, 0), width))

        rng = ServerTextRange(clamp(span.line, span.column), clamp(span.end_line, span.end_column))
        codec = codec or self.workspace.position_codec
        return codec.range_to_client_units(lines, rng)

    def lsp_diagnostic(self, text: str, d: Diagnostic, uri: str) -> T.Diagnostic:
        related = [T.DiagnosticRelatedInformation(T.Location(uri, self.to_range(text, n.span)),
                                                  n.message)
                   for n in d.notes if n.span is not None]
        severity = T.DiagnosticSeverity.Error if d.severity == "error" else (
            T.DiagnosticSeverity.Warning)
        return T.Diagnostic(range=self.to_range(text, d.span), message=d.message,
                            severity=severity, source="mbslc",
                            related_information=related or None)

    def publish(self, uri: str, version: Optional[int], text: str, diags) -> None:
        self.text_document_publish_diagnostics(T.PublishDiagnosticsParams(
            uri=uri, version=version,
            diagnostics=[self.lsp_diagnostic(text, d, uri) for d in diags]))

    # -- analyses --------------------------------------------------------------
    def current(self, uri: str) -> Analysis:
        """The analysis of the document as it is now (computed here if the worker has not)."""
        doc = self.workspace.get_text_document(uri)
        have = self.analyses.get(uri)
        if have is not None and have[0] == doc.version and have[1].text == doc.source:
            return have[1]
        a = analyze(doc.source, _path(uri))
        self._store(uri, doc.version, a)
        return a

    def _store(self, uri: str, version, a: Analysis) -> None:
        self.analyses[uri] = (version, a)
        if a.program is not None:
            self.last_good[uri] = a

    def schedule(self, uri: str, delay: float) -> None:
        old = self.tasks.pop(uri, None)
        if old is not None:
            old.cancel()
        self.tasks[uri] = asyncio.get_running_loop().create_task(self.check(uri, delay))

    async def check(self, uri: str, delay: float) -> None:
        loop = asyncio.get_running_loop()
        if delay:
            await asyncio.sleep(delay)
        doc = self.workspace.get_text_document(uri)
        version, text = doc.version, doc.source
        a = await loop.run_in_executor(self.pool, analyze, text, _path(uri))
        if self.workspace.get_text_document(uri).version != version:
            return
        self._store(uri, version, a)
        self.publish(uri, version, text, a.diagnostics)
        if a.system is None:
            return
        await asyncio.sleep(FULL_CHECK_DELAY)
        diags = await loop.run_in_executor(self.pool, finish, a)
        if self.workspace.get_text_document(uri).version != version:
            return
        if len(diags) != len(a.diagnostics):
            self.publish(uri, version, text, diags)


server = MbslServer()


@server.feature(T.TEXT_DOCUMENT_DID_OPEN)
async def did_open(ls: MbslServer, params: T.DidOpenTextDocumentParams):
    ls.schedule(params.text_document.uri, 0.0)


@server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
async def did_change(ls: MbslServer, params: T.DidChangeTextDocumentParams):
    ls.schedule(params.text_document.uri, DEBOUNCE)


@server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
def did_close(ls: MbslServer, params: T.DidCloseTextDocumentParams):
    uri = params.text_document.uri
    task = ls.tasks.pop(uri, None)
    if task is not None:
        task.cancel()
    ls.analyses.pop(uri, None)
    ls.last_good.pop(uri, None)
    ls.text_document_publish_diagnostics(T.PublishDiagnosticsParams(uri=uri, diagnostics=[]))


def _name_at(ls: MbslServer, uri: str, pos: T.Position):
    doc = ls.workspace.get_text_document(uri)
    a = ls.current(uri)
    if a.program is None:
        a = ls.last_good.get(uri)
        if a is None:
            return None, None, None
    p = doc.position_from_client_units(pos)
    hit = a.name_at(p.line + 1, p.character + 1)
    return a, doc, hit


@server.feature(T.TEXT_DOCUMENT_HOVER)
def hover(ls: MbslServer, params: T.HoverParams) -> Optional[T.Hover]:
    a, doc, hit = _name_at(ls, params.text_document.uri, params.position)
    if hit is None:
        return None
    span, name = hit
    text = a.hover(name)
    if text is None:
        return None
    return T.Hover(contents=T.MarkupContent(kind=T.MarkupKind.Markdown, value=text),
                   range=ls.to_range(doc.source, span))


@server.feature(T.TEXT_DOCUMENT_DEFINITION)
def definition(ls: MbslServer, params: T.DefinitionParams) -> Optional[T.Location]:
    uri = params.text_document.uri
    a, doc, hit = _name_at(ls, uri, params.position)
    if hit is None:
        return None
    sym = a.lookup(hit[1])
    if sym is None or sym.span is None:
        return None
    return T.Location(uri=uri, range=ls.to_range(doc.source, sym.span))


@server.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
def document_symbols(ls: MbslServer, params: T.DocumentSymbolParams):
    uri = params.text_document.uri
    a = ls.current(uri)
    if a.program is None:
        a = ls.last_good.get(uri)
        if a is None:
            return []
    text = ls.workspace.get_text_document(uri).source
    out = []
    for sym in a.outline:
        item = ls.to_range(text, sym.item_span)
        sel = ls.to_range(text, sym.span)
        if a.text != text:  # positions of an older text: keep them inside the document
            sel = item = T.Range(sel.start, sel.start)
        out.append(T.DocumentSymbol(name=sym.name, kind=_SYMBOL_KINDS[sym.kind], range=item,
                                    selection_range=sel, detail=sym.detail))
    return out


@server.feature(T.TEXT_DOCUMENT_FORMATTING)
def formatting(ls: MbslServer, params: T.DocumentFormattingParams):
    doc = ls.workspace.get_text_document(params.text_document.uri)
    text = doc.source
    try:
        new = format_text(text, _path(params.text_document.uri))
    except MbslError:
        return None  # the diagnostic says why
    if new == text:
        return []
    # the whole document: up to the start of the line after the last one
    lines = lines_with_ends(text)
    end = T.Position(len(lines), 0)
    if text and not text.endswith(("\n", "\r")):
        end = ls.to_range(text, Span("", end.line, 1, end.line, len(lines[-1]) + 1)).end
    return [T.TextEdit(range=T.Range(T.Position(0, 0), end), new_text=new)]


@server.feature(T.TEXT_DOCUMENT_COMPLETION,
                T.CompletionOptions(trigger_characters=[]))
def completion(ls: MbslServer, params: T.CompletionParams) -> T.CompletionList:
    uri = params.text_document.uri
    a = ls.current(uri)
    if a.program is None:
        a = ls.last_good.get(uri)
    items = [T.CompletionItem(label=label, kind=_COMPLETION_KINDS.get(kind),
                              detail=detail)
             for label, kind, detail in completions(a)]
    return T.CompletionList(is_incomplete=False, items=items)


def serve() -> None:
    server.start_io()
