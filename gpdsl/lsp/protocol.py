"""The wire: reading messages off stdin and answering every request, whatever comes.

pygls's own reader matches only ``Content-Length: N\\r\\n`` exactly; any other
spelling of the header (``content-length: N``, no space, two spaces, LF line
ends) made it skip that message and, its byte count lost, every later one:
the server hung for good, ``shutdown`` and ``exit`` included. And a request it
could not structure (a position with line -1, no params, ``"jsonrpc": "1.0"``)
got no response at all, only a ``window/showMessage`` popup, so the client
waited forever. This module replaces that loop:

* **Framing** (:func:`read_message`): header lines end at ``\\r\\n`` or ``\\n``;
  the ``Content-Length`` header is found case-insensitively, with any spaces
  around the colon, anywhere in the line (so junk before a header does not
  lose it). A header block without one, or with lines that are no header, gets
  a parse error (``id: null``) and reading goes on with the next line. Reading
  never stops before end of input.
* **Checking** (:func:`dispatch`): what JSON-RPC 2.0 and the protocol require
  of a message before it reaches pygls: a body that is not JSON is a parse
  error (-32700); not an object, a ``jsonrpc`` other than ``"2.0"``, an id that
  is neither a number nor a string, a method that is not a string, or any
  request but ``exit`` after ``shutdown`` is an invalid request (-32600); params
  that do not fit the method's types are invalid params (-32602), with what
  was wrong. Every request gets exactly one response; a bad notification is
  logged and dropped (there is no one to answer).

The rest (the handlers, the results) is pygls's, through its protocol object.
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import reprlib
import threading
from collections.abc import Callable
from typing import Any, BinaryIO
from urllib.parse import unquote

from lsprotocol import types as T
from pygls.exceptions import JsonRpcInvalidParams
from pygls.protocol import LanguageServerProtocol
from pygls.protocol.json_rpc import (JsonRPCNotification, JsonRPCRequestMessage,
                                     JsonRPCResponseMessage)
from pygls.protocol.language_server import lsp_method

__all__ = ["GpdslProtocol", "read_message", "dispatch", "run", "PARSE_ERROR",
           "INVALID_REQUEST", "INVALID_PARAMS", "MAX_LINE", "MAX_BODY"]

log = logging.getLogger("gpdsl.lsp")

PARSE_ERROR = -32700
INVALID_REQUEST = -32600
INVALID_PARAMS = -32602
INTERNAL_ERROR = -32603
#: A header line longer than this is read in pieces (each one junk), so a
#: stream without newlines cannot make one read grow without bound.
MAX_LINE = 64 * 1024
#: The largest body read. Larger ones are refused unread (a parse error); their
#: bytes are then read as junk header lines until the next ``Content-Length``.
MAX_BODY = 256 * 1024 * 1024

_LENGTH = re.compile(rb"content-length[ \t]*:[ \t]*(\d+)", re.IGNORECASE)
_HEADER = re.compile(rb"[A-Za-z0-9-]+[ \t]*:.*")


class GpdslProtocol(LanguageServerProtocol):
    """pygls's protocol, quiet about documents it was never given."""

    @lsp_method(T.TEXT_DOCUMENT_DID_CHANGE)
    def lsp_text_document__did_change(self, params: T.DidChangeTextDocumentParams
                                      ) -> Any:
        # pygls raises KeyError for a document never opened (or closed), which
        # became an "Error in server: KeyError" popup: the client's mistake is
        # logged, and there is nothing to update.
        if self.workspace.text_documents.get(unquote(params.text_document.uri)) is None:
            log.warning("didChange for a document that is not open: %s",
                        params.text_document.uri)
            return None
        return (yield from super().lsp_text_document__did_change(params))


def _error(msg_id: Any, code: int, message: str) -> dict[str, Any]:
    return {"jsonrpc": "2.0", "id": msg_id, "error": {"code": code, "message": message}}


def _valid_id(value: Any) -> bool:
    return isinstance(value, str) or (isinstance(value, int) and not isinstance(value, bool))


def _why(exc: BaseException) -> str:
    """What was wrong with a message's params, in a line (cattrs's paths)."""
    cause = exc.__cause__ if isinstance(exc, JsonRpcInvalidParams) else exc
    try:
        from cattrs import BaseValidationError, transform_error

        if isinstance(cause, BaseValidationError):
            return "; ".join(transform_error(cause))[:500]
    except Exception:  # an older cattrs: the exception's own text will do
        pass
    return str(cause)[:500] or type(cause).__name__


def read_message(readline: Callable[[], bytes], read: Callable[[int], bytes]
                 ) -> tuple[bytes | None, str | None, bool]:
    """Read one header block and its body: ``(body, problem, at_end)``.

    ``body`` is None when there is none to hand on; ``problem`` then says why in
    a line, for a parse error (None for blank lines between messages). Junk
    lines in front of a good header are reported and the message after them
    still read. ``at_end`` is True at end of input."""
    length: int | None = None
    junk = 0
    seen = False
    while True:
        line = readline()
        if not line:
            return None, None, True
        if not line.strip():  # the blank line that ends the header block
            if length is not None:
                break
            if seen:
                return None, "a message without a Content-Length header", False
            continue  # blank lines between messages
        seen = True
        found = _LENGTH.search(line)
        if found is not None and length is None:
            length = int(found.group(1))
            if found.start() > 0:
                junk += 1
        elif not _HEADER.fullmatch(line.rstrip(b"\r\n")):
            junk += 1
    if length > MAX_BODY:
        return None, f"Content-Length {length} is over the limit of {MAX_BODY} bytes", False
    body = read(length) if length else b""
    if len(body) < length:
        return None, None, True  # the input ended inside the body
    if junk:
        # The message itself is good: hand it on, and say what came before it.
        return body, f"{junk} line(s) before the header are no header", False
    return body, None, False


def dispatch(protocol: LanguageServerProtocol, body: bytes,
             send: Callable[[dict[str, Any]], None]) -> None:
    """Check one message (module notes) and hand it to pygls, or answer the error."""
    try:
        _dispatch(protocol, body, send)
    except (Exception, RecursionError):  # whatever a message holds, the reading goes on
        log.exception("could not handle a message")
        send(_error(None, INVALID_REQUEST, "Invalid request: the message could not be "
                                           "handled (see the server's log)"))


def _dispatch(protocol: LanguageServerProtocol, body: bytes,
              send: Callable[[dict[str, Any]], None]) -> None:
    try:
        data = json.loads(body.decode("utf-8"))
    except (ValueError, RecursionError) as err:  # UnicodeDecodeError is a ValueError
        send(_error(None, PARSE_ERROR, f"Parse error: {str(err)[:200]}"))
        return
    if not isinstance(data, dict):
        send(_error(None, INVALID_REQUEST, "Invalid request: a message is a JSON object"
                    + (" (batches are not part of the protocol)"
                       if isinstance(data, list) else "")))
        return
    method = data.get("method")
    has_id = "id" in data
    msg_id = data.get("id")
    if "method" not in data:
        if has_id and ("result" in data or "error" in data):
            _hand_on(protocol, data, None)  # the client's answer to a request of ours
            return
        send(_error(msg_id if _valid_id(msg_id) else None, INVALID_REQUEST,
                    "Invalid request: no method"))
        return
    answer_to = msg_id if _valid_id(msg_id) else None
    if data.get("jsonrpc") != "2.0":
        if has_id:
            send(_error(answer_to, INVALID_REQUEST,
                        f"Invalid request: jsonrpc must be \"2.0\", found "
                        f"{reprlib.repr(data.get('jsonrpc'))}"))
        else:
            log.warning("dropped a notification with jsonrpc %s",
                        reprlib.repr(data.get("jsonrpc")))
        return
    if has_id and not _valid_id(msg_id):
        send(_error(None, INVALID_REQUEST,
                    f"Invalid request: an id is a number or a string, found "
                    f"{reprlib.repr(msg_id)}"))
        return
    if not isinstance(method, str):
        if has_id:
            send(_error(msg_id, INVALID_REQUEST, "Invalid request: method must be a string"))
        return
    if protocol._shutdown and method != T.EXIT:
        if has_id:
            send(_error(msg_id, INVALID_REQUEST,
                        f"Invalid request: {method} after shutdown (only exit may follow)"))
        return
    _hand_on(protocol, data, msg_id if has_id else None, send)


def _hand_on(protocol: LanguageServerProtocol, data: dict[str, Any], msg_id: Any,
             send: Callable[[dict[str, Any]], None] | None = None) -> None:
    """Structure a checked message with pygls's types and let pygls handle it."""
    try:
        message = _structure(protocol, data)
    except Exception as err:
        if send is not None and msg_id is not None:
            send(_error(msg_id, INVALID_PARAMS, f"Invalid params: {_why(err)}"))
        else:
            log.warning("dropped a message that does not fit its method: %s", _why(err))
        return
    if msg_id is not None and "method" in data and not hasattr(message, "id"):
        # A notification's method with an id: pygls would handle it as the
        # notification and answer nothing, and the client would wait for good.
        if send is not None:
            send(_error(msg_id, INVALID_REQUEST, f"Invalid request: {data['method']} is a "
                                                 "notification and takes no id"))
        return
    try:
        protocol.handle_message(message)
    except Exception:  # pygls answers a request's failure itself; this is the rest
        log.exception("could not handle %s", data.get("method", "a response"))
        if send is not None and msg_id is not None:
            send(_error(msg_id, INTERNAL_ERROR, "Internal error (see the server's log)"))


def _structure(protocol: LanguageServerProtocol, data: dict[str, Any]) -> Any:
    # pygls's structure_message, without its traceback in the log for every
    # message a client gets wrong.
    conv = protocol._converter
    if "method" not in data:
        if "error" in data:
            return conv.structure(data, T.ResponseErrorMessage)
        kind = protocol._result_types.pop(data["id"], None)
        return conv.structure(data, kind or JsonRPCResponseMessage)
    kind = protocol.get_message_type(data["method"])
    if "id" in data:
        return conv.structure(data, kind or JsonRPCRequestMessage)
    return conv.structure(data, kind or JsonRPCNotification)


async def run(stop: threading.Event, stdin: BinaryIO, protocol: LanguageServerProtocol,
              executor: Any) -> None:
    """Read and dispatch messages until end of input, ``exit`` or ``stop``."""
    loop = asyncio.get_running_loop()

    def send(message: dict[str, Any]) -> None:
        protocol._send_data(message)

    def one() -> tuple[bytes | None, str | None, bool]:
        return read_message(lambda: stdin.readline(MAX_LINE), stdin.read)

    while not stop.is_set():
        body, problem, at_end = await loop.run_in_executor(executor, one)
        if problem is not None:
            log.warning("bad message framing: %s", problem)
            send(_error(None, PARSE_ERROR, f"Parse error: {problem}"))
        if body is not None:
            dispatch(protocol, body, send)
        if at_end:
            return
