"""The language server: pygls handlers over the pure analysis.

``didOpen`` and ``didChange`` only mark the document stale (pygls keeps its
text and version) and start a timer: :data:`DEBOUNCE` seconds after the
document's last change, its text is analysed and the diagnostics published,
with the version they are of. A change before the timer fires restarts it, so
a burst of typing costs one analysis, of the newest text; a version already
replaced is never analysed. A request (hover, completion, definition,
references, formatting, symbols) that finds its document stale analyses it
then and there, so every answer is about the text the client has now; each
request is then a lookup in that analysis (:mod:`gpdsl.lsp.hover`,
:mod:`~gpdsl.lsp.completion`, :mod:`~gpdsl.lsp.navigation`). Completion also
gets the last good parse of each creature of the document, so a creature being
edited still offers its parts.

Positions are converted here and only here (:class:`Positions`): the package
works in code points on gpdsl's lines, which end at ``\n`` only (a CRLF line
keeps its ``\r``); the client counts in the position encoding negotiated at
``initialize`` (UTF-16 unless it offers UTF-8 or UTF-32) on the protocol's
lines, which end at ``\n``, ``\r\n`` or a lone ``\r``. A position inside a
line break (between ``\r`` and ``\n``, or on a ``\r``) is the end of its line.

No handler lets an exception out: a bug becomes a logged message (the log,
and ``window/logMessage`` to the client) and an empty answer, never a dead
server or an error popup on every keystroke. A request about a document that
is not open gets an empty answer. Reading the wire and answering malformed
messages is :mod:`gpdsl.lsp.protocol`'s. Protocol output goes to the real
stdout; ``sys.stdout`` is pointed at stderr so a stray print cannot corrupt it.
"""

from __future__ import annotations

import asyncio
import bisect
import functools
import logging
import re
import sys
import threading
import traceback
from collections.abc import Callable
from typing import Any, TypeVar, cast

from lsprotocol import types as T
from pygls.io_ import StdoutWriter
from pygls.lsp.server import LanguageServer

from gpdsl import __version__
from gpdsl.syntax import ast as A
from gpdsl.syntax.parser import parse
from gpdsl.syntax.printer import WIDTH, format
from gpdsl.lsp import completion, fixes, hover, navigation
from gpdsl.lsp.analysis import Analysis, analyse
from gpdsl.lsp.index import Symbol
from gpdsl.lsp.protocol import GpdslProtocol, run
from gpdsl.lsp.tokens import Lines, Span

__all__ = ["serve", "make_server"]

log = logging.getLogger("gpdsl.lsp")
#: Seconds from a document's last change to the publication of its diagnostics.
DEBOUNCE = 0.2
F = TypeVar("F", bound=Callable[..., Any])

_SYMBOL_KINDS = {
    "creature": T.SymbolKind.Struct, "bone": T.SymbolKind.Field,
    "joint": T.SymbolKind.Property, "spring": T.SymbolKind.Event,
    "claw": T.SymbolKind.Event, "angular": T.SymbolKind.Event,
    "motor": T.SymbolKind.Event, "setting": T.SymbolKind.Constant,
    "controller": T.SymbolKind.Function, "assign": T.SymbolKind.Variable,
    "let": T.SymbolKind.Constant,
    "sequence": T.SymbolKind.Array,
}
_ITEM_KINDS = {
    "bone": T.CompletionItemKind.Field, "joint": T.CompletionItemKind.Property,
    "spring": T.CompletionItemKind.Event, "claw": T.CompletionItemKind.Event,
    "angular": T.CompletionItemKind.Event, "motor": T.CompletionItemKind.Event,
    "command": T.CompletionItemKind.EnumMember, "keyword": T.CompletionItemKind.Keyword,
    "sensor": T.CompletionItemKind.Function, "function": T.CompletionItemKind.Function,
    "target": T.CompletionItemKind.Variable, "creature": T.CompletionItemKind.Class,
    "point": T.CompletionItemKind.EnumMember, "let": T.CompletionItemKind.Variable,
}


class _Doc:
    """What the server keeps of an open document."""

    __slots__ = ("analysis", "creatures", "version", "stale", "timer")

    def __init__(self) -> None:
        self.analysis: Analysis | None = None
        #: the version of the text ``analysis`` is of
        self.version: int | None = None
        #: True when the text changed since it was last analysed
        self.stale = True
        #: the pending publication of its diagnostics
        self.timer: asyncio.TimerHandle | None = None
        #: the last good parse of each creature ever seen in this document
        self.creatures: dict[str, A.Creature] = {}


#: A line break as the protocol counts them.
_BREAK = re.compile(r"\r\n|\r|\n")


class Positions:
    """gpdsl's positions of one text <-> the client's (module notes).

    gpdsl's lines end at ``\n`` only; the client's also at a lone ``\r``, and
    neither counts the ``\r`` of ``\r\n`` as part of a line. Without a ``\r``
    in the text the two line tables agree and only columns are converted."""

    __slots__ = ("lines", "enc", "starts", "ends")

    def __init__(self, lines: Lines, enc: str) -> None:
        self.lines = lines
        self.enc = enc
        text = lines.text
        #: the client's line starts and ends (offsets), or None: gpdsl's lines
        self.starts: list[int] | None = None
        self.ends: list[int] = []
        if "\r" in text:
            starts, ends = [0], []
            for m in _BREAK.finditer(text):
                ends.append(m.start())
                starts.append(m.end())
            ends.append(len(text))
            self.starts, self.ends = starts, ends

    def count(self) -> int:
        """How many lines the client sees."""
        return len(self.lines) if self.starts is None else len(self.starts)

    def _text(self, n: int) -> tuple[int, str]:
        """The client's line ``n``: its offset and its text without the break."""
        if self.starts is None:
            return self.lines.starts[n], self.lines.line(n)
        a = self.starts[n]
        return a, self.lines.text[a:self.ends[n]]

    def _units(self, s: str) -> int:
        if self.enc == "utf-32" or s.isascii():
            return len(s)
        if self.enc == "utf-8":
            return len(s.encode("utf-8", "surrogatepass"))
        return len(s.encode("utf-16-le", "surrogatepass")) // 2

    def to_client(self, line: int, col: int) -> tuple[int, int]:
        """gpdsl's 0-based ``(line, col)`` -> the client's, clamped into the text."""
        if line < 0:
            return 0, 0
        if line >= len(self.lines):
            line, col = self.lines.end()
        if self.starts is None:
            text = self.lines.line(line)
            return line, self._units(text[:max(0, col)])
        offset = self.lines.offset(line, col)
        n = bisect.bisect_right(self.starts, offset) - 1
        a = self.starts[n]
        return n, self._units(self.lines.text[a:min(offset, self.ends[n])])

    def from_client(self, line: int, character: int) -> tuple[int, int]:
        """The client's position -> gpdsl's, clamped to the end of its line (past
        the last line: the end of the text)."""
        if line >= self.count():
            return self.lines.end()
        a, text = self._text(line)
        i = len(text)
        if self.enc == "utf-32" or text.isascii():
            i = min(character, len(text))
        else:
            units = 0
            for k, ch in enumerate(text):
                if units >= character:
                    i = k
                    break
                if self.enc == "utf-8":
                    units += len(ch.encode("utf-8", "surrogatepass"))
                else:
                    units += 2 if ord(ch) > 0xFFFF else 1
        if self.starts is None:
            return line, i
        return self.lines.position(a + i)

    def past_end(self, line: int, character: int) -> bool:
        """True if the client's position is past the end of its line or the text."""
        if line >= self.count():
            return True
        return character > self._units(self._text(line)[1])


class GpdslServer(LanguageServer):
    def __init__(self) -> None:
        # Full sync: the client sends the whole text on every change. The whole
        # text is analysed anyway, and pygls applies incremental edits on
        # str.splitlines() lines, which also break at form feeds and U+2028,
        # where the client does not: its copy of such a file would drift.
        super().__init__("gpdsl", __version__,
                         text_document_sync_kind=T.TextDocumentSyncKind.Full,
                         protocol_cls=GpdslProtocol)
        self.docs: dict[str, _Doc] = {}
        self._positions: dict[int, Positions] = {}

    def report_server_error(self, error: Exception, source: Any) -> None:
        # pygls's default shows every failed notification as an "Error in server"
        # popup; the log and the client's log of the server take it instead.
        _report(self, getattr(source, "__name__", "a message"),
                f"{type(error).__name__}: {error}\n")

    # --- positions ----------------------------------------------------------------------
    def _encoding(self) -> str:
        enc = self.workspace.position_encoding
        if isinstance(enc, T.PositionEncodingKind):
            return str(enc.value)
        return str(enc or "utf-16")

    def positions(self, lines: Lines) -> Positions:
        """The converter for one text (kept while the text is current: building it
        reads the whole text, and a request converts dozens of positions)."""
        enc = self._encoding()
        kept = self._positions.get(id(lines))
        if kept is not None and kept.lines is lines and kept.enc == enc:
            return kept
        if len(self._positions) >= 8:  # texts of closed or replaced versions: let them go
            self._positions.clear()
        made = self._positions[id(lines)] = Positions(lines, enc)
        return made

    def to_client(self, lines: Lines, line: int, col: int) -> T.Position:
        n, c = self.positions(lines).to_client(line, col)
        return T.Position(line=n, character=c)

    def from_client(self, lines: Lines, pos: T.Position) -> tuple[int, int]:
        return self.positions(lines).from_client(pos.line, pos.character)

    def past_end(self, lines: Lines, pos: T.Position) -> bool:
        """True if the client's position is past the end of its line (or of the
        text), where :meth:`from_client` would clamp it back."""
        return self.positions(lines).past_end(pos.line, pos.character)

    def range(self, lines: Lines, span: Span) -> T.Range:
        return T.Range(start=self.to_client(lines, span.line, span.col),
                       end=self.to_client(lines, span.end_line, span.end_col))

    # --- documents ------------------------------------------------------------------------
    def changed(self, uri: str) -> None:
        """The document's text is new (pygls has stored it): mark it stale and
        (re)start the timer that publishes its diagnostics."""
        state = self.docs.setdefault(uri, _Doc())
        state.stale = True
        if state.timer is not None:
            state.timer.cancel()
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:  # no event loop (called directly): publish now
            state.timer = None
            self.publish(uri)
            return
        state.timer = loop.call_later(DEBOUNCE, self._due, uri)

    def closed(self, uri: str) -> None:
        state = self.docs.pop(uri, None)
        if state is not None and state.timer is not None:
            state.timer.cancel()

    def _due(self, uri: str) -> None:
        state = self.docs.get(uri)
        if state is None:
            return
        state.timer = None
        try:
            self.publish(uri)
        except Exception:
            _report(self, "publish", traceback.format_exc())

    def publish(self, uri: str) -> None:
        """Publish the diagnostics of the document's current text (analysed now
        if a request has not already done it)."""
        a = self.analysis(uri)
        state = self.docs.get(uri)
        if a is None or state is None:
            return
        diagnostics = [self.diagnostic(a, d) for d in a.diagnostics]
        self.text_document_publish_diagnostics(
            T.PublishDiagnosticsParams(uri=uri, diagnostics=diagnostics, version=state.version))

    def diagnostic(self, a: Analysis, d: Any) -> T.Diagnostic:
        """A diagnostic of the analysis as the client gets it."""
        return T.Diagnostic(
            range=self.range(a.lines, d.span), message=d.message, source="gpdsl",
            severity=T.DiagnosticSeverity.Error if d.severity == "error"
            else T.DiagnosticSeverity.Warning, code=d.source)

    def analysis(self, uri: str) -> Analysis | None:
        """The analysis of an open document's current text, made now if the text
        changed since the last one (None for a document never opened: the client
        owns the text, and the server does not read it from disk)."""
        state = self.docs.get(uri)
        if state is None:
            return None
        if state.stale:
            doc = self.workspace.get_text_document(uri)
            a = analyse(doc.source, filename=doc.path or uri)
            state.analysis, state.version, state.stale = a, doc.version, False
            state.creatures.update(a.creatures)
        return state.analysis

    def markdown(self) -> bool:
        caps = self.client_capabilities.text_document
        formats = caps.hover.content_format if caps and caps.hover else None
        return not formats or T.MarkupKind.Markdown in formats

    def hierarchical(self) -> bool:
        caps = self.client_capabilities.text_document
        ds = caps.document_symbol if caps else None
        return bool(ds and ds.hierarchical_document_symbol_support)


def _report(ls: GpdslServer, what: str, trace: str) -> None:
    """Log a failure, and tell the client (its log of the server)."""
    text = f"gpdsl lsp: {what} failed:\n{trace}"
    log.error(text)
    try:
        ls.window_log_message(T.LogMessageParams(type=T.MessageType.Error, message=text))
    except Exception:  # the connection itself is gone: the log has it
        pass


def _guarded(default: Any) -> Callable[[F], F]:
    """A handler that logs what it raises and answers ``default`` instead."""
    def wrap(fn: F) -> F:
        @functools.wraps(fn)
        def run(ls: GpdslServer, params: Any) -> Any:
            try:
                return fn(ls, params)
            except Exception:
                _report(ls, fn.__name__, traceback.format_exc())
                return default
        # run takes fn's arguments and returns what fn returns (or default).
        return cast(F, run)
    return wrap


def make_server() -> GpdslServer:
    server = GpdslServer()

    @server.feature(T.TEXT_DOCUMENT_DID_OPEN)
    @_guarded(None)
    def did_open(ls: GpdslServer, params: T.DidOpenTextDocumentParams) -> None:
        ls.changed(params.text_document.uri)

    @server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
    @_guarded(None)
    def did_change(ls: GpdslServer, params: T.DidChangeTextDocumentParams) -> None:
        ls.changed(params.text_document.uri)

    @server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
    @_guarded(None)
    def did_close(ls: GpdslServer, params: T.DidCloseTextDocumentParams) -> None:
        uri = params.text_document.uri
        ls.closed(uri)
        ls.text_document_publish_diagnostics(T.PublishDiagnosticsParams(uri=uri, diagnostics=[]))

    @server.feature(T.TEXT_DOCUMENT_FORMATTING)
    @_guarded([])
    def formatting(ls: GpdslServer, params: T.DocumentFormattingParams) -> list[T.TextEdit]:
        a = ls.analysis(params.text_document.uri)
        if a is None or not a.clean or a.module is None:
            return []  # what does not parse is not formatted (gpdsl fmt refuses it too)
        new = format(a.module, width=WIDTH)
        if new == a.text or parse(new) != a.module:  # never an edit that changes the program
            return []
        end = a.lines.end()
        return [T.TextEdit(range=T.Range(start=T.Position(line=0, character=0),
                                         end=ls.to_client(a.lines, *end)), new_text=new)]

    @server.feature(T.TEXT_DOCUMENT_HOVER)
    @_guarded(None)
    def on_hover(ls: GpdslServer, params: T.HoverParams) -> T.Hover | None:
        a = ls.analysis(params.text_document.uri)
        if a is None or ls.past_end(a.lines, params.position):
            return None
        found = hover.hover(a, *ls.from_client(a.lines, params.position))
        if found is None:
            return None
        kind = T.MarkupKind.Markdown if ls.markdown() else T.MarkupKind.PlainText
        return T.Hover(contents=T.MarkupContent(kind=kind, value=found.markdown),
                       range=ls.range(a.lines, found.span))

    @server.feature(T.TEXT_DOCUMENT_DEFINITION)
    @_guarded(None)
    def on_definition(ls: GpdslServer, params: T.DefinitionParams) -> T.Location | None:
        a = ls.analysis(params.text_document.uri)
        if a is None:
            return None
        span = navigation.definition(a, *ls.from_client(a.lines, params.position))
        if span is None:
            return None
        return T.Location(uri=params.text_document.uri, range=ls.range(a.lines, span))

    @server.feature(T.TEXT_DOCUMENT_REFERENCES)
    @_guarded([])
    def on_references(ls: GpdslServer, params: T.ReferenceParams) -> list[T.Location]:
        a = ls.analysis(params.text_document.uri)
        if a is None:
            return []
        spans = navigation.references(a, *ls.from_client(a.lines, params.position),
                                      include_declaration=params.context.include_declaration)
        return [T.Location(uri=params.text_document.uri, range=ls.range(a.lines, s))
                for s in spans]

    @server.feature(T.TEXT_DOCUMENT_RENAME)
    @_guarded(None)
    def on_rename(ls: GpdslServer, params: T.RenameParams) -> T.WorkspaceEdit | None:
        uri = params.text_document.uri
        a = ls.analysis(uri)
        if a is None:
            return None
        try:
            spans = navigation.rename(a, *ls.from_client(a.lines, params.position),
                                      params.new_name)
        except navigation.RenameError as err:
            ls.window_show_message(T.ShowMessageParams(type=T.MessageType.Warning,
                                                       message=str(err)))
            return None
        if spans is None:
            return None
        return T.WorkspaceEdit(changes={uri: [
            T.TextEdit(range=ls.range(a.lines, s), new_text=params.new_name) for s in spans]})

    @server.feature(T.TEXT_DOCUMENT_COMPLETION,
                    T.CompletionOptions(trigger_characters=["(", ",", "."]))
    @_guarded(None)
    def on_completion(ls: GpdslServer, params: T.CompletionParams) -> T.CompletionList | None:
        uri = params.text_document.uri
        a = ls.analysis(uri)
        if a is None:
            return None
        state = ls.docs[uri]
        items = completion.complete(a, *ls.from_client(a.lines, params.position),
                                    creatures={**state.creatures, **a.creatures})
        return T.CompletionList(is_incomplete=False, items=[
            T.CompletionItem(
                label=it.label, kind=_ITEM_KINDS.get(it.kind), detail=it.detail,
                documentation=it.doc or None, sort_text=f"{n:04d}", filter_text=it.label,
                text_edit=T.TextEdit(range=ls.range(a.lines, it.replace), new_text=it.insert))
            for n, it in enumerate(items)])

    @server.feature(T.TEXT_DOCUMENT_CODE_ACTION,
                    T.CodeActionOptions(code_action_kinds=[T.CodeActionKind.QuickFix]))
    @_guarded([])
    def on_code_action(ls: GpdslServer, params: T.CodeActionParams) -> list[T.CodeAction]:
        uri = params.text_document.uri
        a = ls.analysis(uri)
        if a is None:
            return []
        start = ls.from_client(a.lines, params.range.start)
        end = ls.from_client(a.lines, params.range.end)
        return [T.CodeAction(
            title=f.title, kind=T.CodeActionKind.QuickFix, is_preferred=True,
            diagnostics=[ls.diagnostic(a, f.diagnostic)],
            edit=T.WorkspaceEdit(changes={uri: [
                T.TextEdit(range=ls.range(a.lines, f.span), new_text=f.text)]}))
            for f in fixes.quick_fixes(a, Span(*start, *end))]

    @server.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    @_guarded([])
    def on_symbols(ls: GpdslServer, params: T.DocumentSymbolParams
                   ) -> list[T.DocumentSymbol] | list[T.SymbolInformation]:
        uri = params.text_document.uri
        a = ls.analysis(uri)
        if a is None:
            return []
        found = navigation.symbols(a)
        if ls.hierarchical():
            return [_symbol(ls, a.lines, s) for s in found]
        flat: list[T.SymbolInformation] = []
        stack: list[tuple[Symbol, str | None]] = [(s, None) for s in reversed(found)]
        while stack:
            s, parent = stack.pop()
            flat.append(T.SymbolInformation(
                name=s.name, kind=_SYMBOL_KINDS.get(s.kind, T.SymbolKind.Object),
                location=T.Location(uri=uri, range=ls.range(a.lines, s.span)),
                container_name=parent))
            stack.extend((c, s.name) for c in reversed(s.children))
        return flat

    return server


def _symbol(ls: GpdslServer, lines: Lines, s: Symbol) -> T.DocumentSymbol:
    return T.DocumentSymbol(
        name=s.name, kind=_SYMBOL_KINDS.get(s.kind, T.SymbolKind.Object),
        detail=s.detail or None, range=ls.range(lines, s.span),
        selection_range=ls.range(lines, s.name_span),
        children=[_symbol(ls, lines, c) for c in s.children])


def serve(log_file: str | None = None) -> int:
    """Run the server on stdin and stdout until the client says exit."""
    if log_file:
        logging.basicConfig(filename=log_file, level=logging.INFO,
                            format="%(asctime)s %(name)s %(levelname)s %(message)s")
        # pygls logs every message it sends or receives at INFO, whole documents
        # included: only its warnings and errors go to the log.
        logging.getLogger("pygls").setLevel(logging.WARNING)
    out = sys.stdout.buffer
    sys.stdout = sys.stderr  # a stray print must not corrupt the protocol stream
    server = make_server()
    log.info("gpdsl lsp %s starting on stdio", __version__)
    # pygls's start_io, with gpdsl's reader (gpdsl.lsp.protocol: lenient framing,
    # an answer to every request).
    stop = threading.Event()
    server._stop_event = stop
    server.protocol.set_writer(StdoutWriter(out))
    code = 0
    try:
        asyncio.run(run(stop, sys.stdin.buffer, server.protocol, server.thread_pool))
    except SystemExit as done:  # the exit notification: 0 after shutdown, else 1
        code = done.code if isinstance(done.code, int) else 0
    except BrokenPipeError:
        log.error("the client closed the connection")
    except KeyboardInterrupt:
        pass
    finally:
        server.shutdown()
    return code
