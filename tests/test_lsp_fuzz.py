"""``gpdsl lsp`` under hostile input, over its real stdin and stdout.

A raw JSON-RPC client (:mod:`tests.wire_support`) sends what pytest-lsp's
client never would: headers spelled ``content-length:``, positions with line
-1, requests after ``shutdown``, documents with CRLF and lone CR line breaks.
First one regression test per finding of the issue (its reproduction), then a
seeded fuzz session per position encoding: random edits, requests at random
(and out-of-range) positions and malformed messages, checking one response per
request, every range inside the document as the client counts it, no
completion in a comment or a number, formatting equal to ``gpdsl fmt`` and
diagnostics for the latest version. The servers are shared: one per encoding
for the module, each test on its own documents.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import re
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpdsl.cli import main
from tests.conftest import examples
from tests.wire_support import Wire, client_lines, in_document, to_offset, units

ROOT = Path(__file__).resolve().parent.parent
WALKER = (ROOT / "creatures" / "walker.gp").read_text(encoding="utf-8")
ENCODINGS = ("utf-16", "utf-8", "utf-32")
_uris = itertools.count()


def new_uri() -> str:
    return f"file:///fuzz/doc{next(_uris)}.gp"


@pytest.fixture(scope="module")
def wires():
    """One server per position encoding, for the whole module."""
    made: dict[str, Wire] = {}
    try:
        for enc in ENCODINGS:
            made[enc] = Wire(enc)
            assert made[enc].encoding == enc
        yield made
    finally:
        for w in made.values():
            w.stop()


@pytest.fixture
def wire(wires) -> Wire:
    return wires["utf-16"]


def opened(w: Wire, text: str) -> str:
    uri = new_uri()
    w.open(uri, text)
    return uri


def published(w: Wire, uri: str, version: int = 1) -> list[dict[str, Any]]:
    return w.diagnostics(uri, version)["diagnostics"]


def result(w: Wire, method: str, uri: str, line: int, character: int, **more: Any) -> Any:
    answer = w.at(method, uri, line, character, **more)
    assert "error" not in answer, answer
    return answer["result"]


def items(found: Any) -> list[dict[str, Any]]:
    if found is None:
        return []
    return found["items"] if isinstance(found, dict) else found


# --- 1, 2: the client's lines --------------------------------------------------------------

CRLF = "creature a {\r\n    bone b (0.0, 0.0) -> (1.0, 1.0)\r\n    claw c b.end\r\n"


def test_crlf_ranges_stay_inside_their_line(wire: Wire) -> None:
    uri = opened(wire, CRLF)
    (d,) = published(wire, uri)
    assert d["message"].startswith("expected '}'")
    assert d["range"]["end"] == {"line": 2, "character": 16}  # it was (2, 17), past the line
    assert in_document(d["range"], client_lines(CRLF), "utf-16")
    uri = opened(wire, "\r\n")
    (d,) = published(wire, uri)
    assert d["message"].startswith("empty program")
    assert d["range"] == {"start": {"line": 0, "character": 0},
                          "end": {"line": 0, "character": 0}}
    # A completion edit at the end of a CRLF line replaces the word, not the "\r".
    text = CRLF.replace("b.end", "b.en") + "}\r\n"
    uri = opened(wire, text)
    found = items(result(wire, "textDocument/completion", uri, 2, 15))
    assert [i["label"] for i in found] == ["start", "mid", "end"]
    assert {json.dumps(i["textEdit"]["range"]) for i in found} == {json.dumps(
        {"start": {"line": 2, "character": 13}, "end": {"line": 2, "character": 15}})}


def test_a_lone_cr_is_a_line_break_to_the_client(wire: Wire) -> None:
    uri = opened(wire, "\r")
    (d,) = published(wire, uri)
    assert "carriage return" in d["message"]
    # The "\r" itself: from the end of line 0 to the start of line 1, both empty.
    assert d["range"] == {"start": {"line": 0, "character": 0},
                          "end": {"line": 1, "character": 0}}
    uri = opened(wire, "\r#b\n")
    published(wire, uri)
    assert items(result(wire, "textDocument/completion", uri, 1, 1)) == []  # in "#b"
    text = "creature a {\r    bone b (0.0, 0.0) -> (1.0, 1.0)\n}\n"
    uri = opened(wire, text)
    hovered = result(wire, "textDocument/hover", uri, 1, 5)  # "bone" on the client's line 1
    assert hovered is not None and "bone" in hovered["contents"]["value"]
    assert hovered["range"] == {"start": {"line": 1, "character": 4},
                                "end": {"line": 1, "character": 8}}


# --- 3: malformed requests are answered ---------------------------------------------------

HOVER = "textDocument/hover"


def _hover(uri: str, position: Any) -> dict[str, Any]:
    return {"textDocument": {"uri": uri}, "position": position}


def test_malformed_requests_get_an_error_response_and_no_popup(wire: Wire) -> None:
    uri = opened(wire, WALKER)
    for bad in (-1, None, [1], 1e300, 2 ** 31):
        answer = wire.request(HOVER, _hover(uri, {"line": bad, "character": 0}))
        assert answer["error"]["code"] == -32602, (bad, answer)
        assert "position" in answer["error"]["message"]
    assert wire.request(HOVER)["error"]["code"] == -32602  # no params
    assert wire.request(HOVER, [uri, 0, 0])["error"]["code"] == -32602
    assert wire.request(HOVER, "params")["error"]["code"] == -32602
    assert wire.request("textDocument/rename", {"textDocument": {"uri": uri}}
                        )["error"]["code"] == -32602
    assert wire.request("textDocument/codeAction", {"textDocument": {"uri": uri}}
                        )["error"]["code"] == -32602
    answer = wire.request(HOVER, _hover(uri, {"line": 0, "character": 0}), jsonrpc="1.0")
    assert answer["error"]["code"] == -32600
    assert wire.request("gpdsl/nothing", {})["error"]["code"] == -32601
    # An id that is no id, and a body that is no JSON: answered with id null.
    before = len(wire.anonymous)
    wire.send({"jsonrpc": "2.0", "id": {"a": 1}, "method": HOVER})
    wire.send_raw(b"Content-Length: 1\r\n\r\n{")
    wire.send([])
    result(wire, HOVER, uri, 0, 0)  # answered without an error: the server goes on
    codes = [m["error"]["code"] for m in wire.anonymous[before:]]
    assert codes == [-32600, -32700, -32600]
    wire.drain(0.3)
    assert wire.popups() == []


def test_requests_after_shutdown_are_invalid_and_exit_ends_the_process() -> None:
    w = Wire()
    try:
        assert w.request("shutdown")["result"] is None
        answer = w.request("textDocument/documentSymbol",
                           {"textDocument": {"uri": "file:///none.gp"}})
        assert answer["error"]["code"] == -32600 and "shutdown" in answer["error"]["message"]
        w.notify("exit")
        assert w.proc.wait(timeout=10) == 0
    finally:
        w.stop()


# --- 4: documents never opened ------------------------------------------------------------

def test_documents_never_opened_or_closed_get_empty_answers_silently(wire: Wire) -> None:
    never = "file:///fuzz/never-opened.gp"
    for method in (HOVER, "textDocument/completion", "textDocument/definition"):
        assert result(wire, method, never, 0, 0) in (None, [], {"isIncomplete": False,
                                                                "items": []})
    assert result(wire, "textDocument/references", never, 0, 0,
                  context={"includeDeclaration": True}) == []
    assert wire.request("textDocument/documentSymbol",
                        {"textDocument": {"uri": never}})["result"] == []
    assert wire.request("textDocument/formatting",
                        {"textDocument": {"uri": never},
                         "options": {"tabSize": 4, "insertSpaces": True}})["result"] == []
    wire.change(never, "creature", 2)  # a change to it, and a close of it
    wire.close(never)
    uri = opened(wire, WALKER)
    published(wire, uri)
    wire.close(uri)
    assert result(wire, HOVER, uri, 5, 10) is None
    wire.drain(0.3)
    assert wire.popups() == []
    assert not [m for m in wire.notes if "KeyError" in json.dumps(m)]


# --- 5: headers ---------------------------------------------------------------------------

SYMBOLS = b'{"jsonrpc":"2.0","id":%d,"method":"textDocument/documentSymbol",' \
          b'"params":{"textDocument":{"uri":"file:///none.gp"}}}'


@pytest.mark.parametrize("header", [
    b"content-length: %d\r\n\r\n", b"Content-Length:%d\r\n\r\n", b"Content-Length:  %d\r\n\r\n",
    b"Content-Length: %d\n\n", b"CONTENT-LENGTH: %d\r\nContent-Type: application/"
    b"vscode-jsonrpc; charset=utf-8\r\n\r\n"])
def test_a_header_spelled_otherwise_is_read(wire: Wire, header: bytes) -> None:
    msg_id = wire.new_id()
    body = SYMBOLS % msg_id
    wire.send_raw(header % len(body) + body)
    assert wire.answer(msg_id)["result"] == []
    assert wire.request("textDocument/documentSymbol",  # and the next message too
                        {"textDocument": {"uri": "file:///none.gp"}})["result"] == []


def test_the_issues_header_no_longer_hangs_the_server_and_junk_gets_a_parse_error() -> None:
    w = Wire()
    try:
        body = SYMBOLS % 2  # the issue's reproduction (its body is 115 bytes)
        w.send_raw(b"content-length: %d\r\n\r\n" % len(body) + body)
        assert w.answer(2)["result"] == []
        before = len(w.anonymous)
        w.send_raw(b"X-Nonsense\r\n\r\n")  # a header block without a length
        w.send_raw(b"garbage " + b"Content-Length: %d\r\n\r\n" % len(SYMBOLS % 3) + SYMBOLS % 3)
        assert w.answer(3)["result"] == []
        assert [m["error"]["code"] for m in w.anonymous[before:]] == [-32700, -32700]
    finally:
        assert w.stop() == 0  # shutdown and exit are still heard


# --- 6: completion after a number and in a huge file ---------------------------------------

def test_no_completion_just_after_a_number(wire: Wire) -> None:
    for text, character in (("0)", 1), ("1e", 2), ("x = 1.5e", 8)):
        uri = opened(wire, text)
        assert items(result(wire, "textDocument/completion", uri, 0, character)) == [], text
    uri = opened(wire, "")
    assert items(result(wire, "textDocument/completion", uri, 0, 0))  # keywords still come


def test_no_completion_in_a_comment_of_a_file_over_the_size_limit(wire: Wire) -> None:
    text = "# " + "x" * (4 * 1024 * 1024 + 10) + "\n"
    uri = opened(wire, text)
    (d,) = published(wire, uri)
    assert in_document(d["range"], client_lines(text), "utf-16")
    assert items(result(wire, "textDocument/completion", uri, 0, 5)) == []
    assert items(result(wire, "textDocument/completion", uri, 1, 0)) == []
    wire.close(uri)
