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
from hypothesis import event, given, settings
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
    # A notification's method with an id is a request to the client: answered.
    answer = wire.request("textDocument/didClose", {"textDocument": {"uri": "file:///x.gp"}})
    assert answer["error"]["code"] == -32600 and "notification" in answer["error"]["message"]
    # An id that is no id, and a body that is no JSON: answered with id null.
    before = len(wire.anonymous)
    wire.send({"jsonrpc": "2.0", "id": {"a": 1}, "method": HOVER})
    wire.send_raw(b"Content-Length: 1\r\n\r\n{")
    wire.send([])
    result(wire, HOVER, uri, 0, 0)  # answered without an error: the server goes on
    codes = [m["error"]["code"] for m in wire.anonymous[before:]]
    assert codes == [-32600, -32700, -32600]
    # Nesting: too deep for json (a parse error), and deep enough to trip a repr.
    wire.send_raw(b"Content-Length: 100000\r\n\r\n" + b"[" * 100_000)
    deep_id = wire.new_id()
    wire.send({"jsonrpc": json.loads("[" * 900 + "]" * 900), "id": deep_id, "method": HOVER})
    assert wire.answer(deep_id)["error"]["code"] == -32600
    assert wire.anonymous[-1]["error"]["code"] == -32700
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


# --- the fuzz session -----------------------------------------------------------------------

#: Pieces texts are made of: gpdsl's own, line breaks of every kind, comments,
#: numbers, characters outside the BMP (two UTF-16 units, four UTF-8 bytes).
FRAGMENTS = [
    "creature a {", "}", "\n", "\r\n", "\r", " ", "    ", "\t",
    "bone b (0.0, 0.0) -> (1.0, 1.0)", "bone d (1.0, 1.0) -> (2.0, 0.0)",
    "joint j b.end d.start", "spring s b.mid d.mid", "claw c b.end", "claw e d.end",
    "controller k for a every 0.2 {", "c = contact(b)", "s = angle(j)", "e = ",
    "sequence q for a every 0.25 {", "c.grip s.stretch", "nop", "b.", "angle(", "for ",
    "# a comment é🙂", "#", "0)", "1e", "1.5", "-90.0", "é", "🙂", "\u2028", "\ufeff", "\x00",
    "if", "then", "else", "and", "(", ")", ",",
]
texts = st.lists(st.one_of(st.sampled_from(FRAGMENTS), st.text(max_size=4)),
                 max_size=40).map("".join)
WALKER_TEXTS = st.sampled_from([
    WALKER, WALKER.replace("\n", "\r\n"), WALKER.replace("\n", "\r"),
    WALKER[:len(WALKER) // 2], WALKER.replace("    ", "  "),  # the last two: to format
    WALKER.replace("\n", "\r\n").replace("    ", "\t")])
#: A text over the size limit, built here (Hypothesis would take seconds to draw it).
HUGE = "# " + "é" * (4 * 1024 * 1024 // 2 + 10) + "\n"
POSITIONAL = [HOVER, "textDocument/completion", "textDocument/definition",
              "textDocument/references"]

#: Malformed requests and the error code each must get.
def _malformed(uri: str) -> list[tuple[dict[str, Any], int]]:
    def hov(**kw: Any) -> dict[str, Any]:
        return {"jsonrpc": "2.0", "method": HOVER, **kw}
    pos = {"line": 0, "character": 0}
    return [
        (hov(params=_hover(uri, {"line": -1, "character": 0})), -32602),
        (hov(params=_hover(uri, {"line": None, "character": 0})), -32602),
        (hov(params=_hover(uri, {"line": [0], "character": 0})), -32602),
        (hov(params=_hover(uri, {"line": 1e300, "character": 0})), -32602),
        (hov(params=_hover(uri, {"line": 0, "character": 2 ** 31})), -32602),
        (hov(), -32602), (hov(params=[1, 2]), -32602), (hov(params="x"), -32602),
        ({"jsonrpc": "2.0", "method": "textDocument/rename",
          "params": {"textDocument": {"uri": uri}, "position": pos}}, -32602),
        ({"jsonrpc": "2.0", "method": "textDocument/codeAction",
          "params": {"textDocument": {"uri": uri}}}, -32602),
        (hov(params=_hover(uri, pos), jsonrpc="1.0"), -32600),
        ({"jsonrpc": "2.0", "method": "gpdsl/unknown", "params": {}}, -32601),
        ({"jsonrpc": "2.0", "method": "initialized", "params": {}}, -32600),
    ]


HEADERS = [b"Content-Length: %d\r\n\r\n", b"content-length: %d\r\n\r\n",
           b"Content-Length:%d\r\n\r\n", b"Content-Length:  %d\r\n\r\n",
           b"Content-Length: %d\n\n", b"junk\r\nContent-Length: %d\r\n\r\n"]

_here = st.tuples(st.just("here"), st.integers(0, 2), st.sampled_from(POSITIONAL),
                 st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 10 ** 6)),
                          min_size=1, max_size=6))
#: Any JSON value (params of the wrong shape, mostly).
json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2 ** 40, 2 ** 40) | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.sampled_from(["textDocument", "uri", "position", "line",
                                       "character", "context", "options", "x"]), inner,
                      max_size=4), max_leaves=12)
#: Requests with random params: each must get one response, a result or an error.
RANDOM_METHODS = POSITIONAL + ["textDocument/documentSymbol", "textDocument/formatting",
                               "textDocument/rename", "textDocument/codeAction",
                               "textDocument/didChange", "gpdsl/unknown"]

ops = st.one_of(
    st.tuples(st.just("random"), st.sampled_from(RANDOM_METHODS), json_values),
    st.tuples(st.just("change"), st.integers(0, 2), texts),
    st.tuples(st.just("change"), st.integers(0, 2), WALKER_TEXTS),
    # (a text over the size limit in a tenth of these: each costs 0.3 s)
    st.tuples(st.just("huge"), st.integers(0, 2), st.integers(0, 9)),
    st.tuples(st.just("ask"), st.integers(0, 2), st.sampled_from(POSITIONAL),
              st.integers(0, 80), st.integers(0, 120), st.integers(0, len(HEADERS) - 1)),
    # Positions inside the current text, and just after a '#' or a digit in it.
    _here,
    st.tuples(st.just("after"), st.integers(0, 2), st.integers(0, 10 ** 6)),
    st.tuples(st.just("whole"), st.integers(0, 2),
              st.sampled_from(["textDocument/formatting", "textDocument/documentSymbol"])),
    # A program that parses, then formatting it.
    st.tuples(st.just("format"), st.integers(0, 2), WALKER_TEXTS),
    st.tuples(st.just("bad"), st.integers(0, 2), st.integers(0, 12)),
    st.tuples(st.just("junk"), st.sampled_from([b"X-Nothing\r\n\r\n", b"\r\n",
                                                b"Content-Length: 2\r\n\r\n{]"])),
    st.tuples(st.just("close"), st.integers(0, 2)),
)


def _fmt(text: str) -> str | None:
    """What ``gpdsl fmt`` makes of ``text`` (the command itself, in this process),
    or None if it refuses the file."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "doc.gp"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        with contextlib.redirect_stderr(io.StringIO()):
            code = main(["fmt", str(path)])
        return path.read_bytes().decode("utf-8") if code == 0 else None


def _ranges(found: Any) -> list[dict[str, Any]]:
    """Every range in a result (hover, locations, completion edits, symbols)."""
    out: list[dict[str, Any]] = []
    stack = [found]
    while stack:
        x = stack.pop()
        if isinstance(x, list):
            stack.extend(x)
        elif isinstance(x, dict):
            for k, v in x.items():
                if k in ("range", "selectionRange") and isinstance(v, dict):
                    out.append(v)
                else:
                    stack.append(v)
    return out


_WORD = re.compile(r"[A-Za-z0-9_.]*\Z")


def _no_completion_here(line: str, character: int, encoding: str) -> bool:
    """True where nothing may be offered: after a '#' (a comment: gpdsl has no
    strings), or in or just after a word that starts with a digit (a number)."""
    k = 0
    n = 0
    while k < len(line) and n < character:
        n += units(line[k], encoding)
        k += 1
    before = line[:k]
    if "#" in before:
        return True
    word = _WORD.search(before)
    return bool(word and word.group() and word.group()[0].isdigit())


class _Session:
    """One example's documents, what was asked and what must be answered."""

    def __init__(self, w: Wire) -> None:
        self.w = w
        self.uris = [new_uri() for _ in range(3)]
        self.texts: list[str | None] = [None, None, None]
        self.versions = [0, 0, 0]
        self.asked: dict[int, tuple[str, int, str | None, int, int, int | str | None]] = {}
        #: responses with id null the session's junk must get, and how many came before
        self.anonymous = 0
        self.anonymous_before = len(w.anonymous)

    def text(self, d: int) -> str:
        if self.texts[d] is None:
            self.set(d, "")
        return self.texts[d]  # type: ignore[return-value]

    def set(self, d: int, text: str) -> None:
        self.versions[d] += 1
        if self.texts[d] is None:
            self.w.open(self.uris[d], text, self.versions[d])
        else:
            self.w.change(self.uris[d], text, self.versions[d])
        self.texts[d] = text

    def ask(self, method: str, d: int, params: dict[str, Any], header: bytes,
            line: int = 0, character: int = 0, code: int | None = None) -> None:
        msg_id = self.w.new_id()
        body = json.dumps({"jsonrpc": "2.0", "id": msg_id, "method": method,
                           "params": params}).encode()
        self.w.send_raw(header % len(body) + body)
        if header.startswith(b"junk"):
            self.anonymous += 1
        self.asked[msg_id] = (method, d, self.texts[d], line, character, code)

    def run(self, op: tuple) -> None:
        kind = op[0]
        if kind == "change":
            self.set(op[1], op[2])
        elif kind == "huge" and op[2] == 0:
            self.set(op[1], HUGE)
        elif kind == "ask":
            _, d, method, line, character, h = op
            params: dict[str, Any] = _hover(self.uris[d], {"line": line,
                                                            "character": character})
            if method.endswith("references"):
                params["context"] = {"includeDeclaration": True}
            self.ask(method, d, params, HEADERS[h], line, character)
        elif kind == "here":
            _, d, method, points = op
            if self.texts[d] is None:  # a document that is open, if one is
                d = next((i for i, t in enumerate(self.texts) if t is not None), d)
            lines = client_lines(self.texts[d] or "")
            for k, m in points:
                line = k % len(lines)
                character = units(lines[line][:m % (len(lines[line]) + 1)],
                                  self.w.encoding)
                self.run(("ask", d, method, line, character, 0))
        elif kind == "after":
            _, d, k = op
            text = self.texts[d]
            spots = [(n, i + 1) for n, line in enumerate(client_lines(text or ""))
                     for i, ch in enumerate(line) if ch in "#0123456789"]
            if text is not None and spots:
                n, i = spots[k % len(spots)]
                line = client_lines(text)[n]
                self.run(("ask", d, "textDocument/completion", n,
                          units(line[:i], self.w.encoding), 0))
        elif kind == "format":
            self.set(op[1], op[2])
            self.run(("whole", op[1], "textDocument/formatting"))
        elif kind == "whole":
            _, d, method = op
            params = {"textDocument": {"uri": self.uris[d]}}
            if method.endswith("formatting"):
                params["options"] = {"tabSize": 4, "insertSpaces": True}
            self.ask(method, d, params, HEADERS[0])
        elif kind == "bad":
            msg, code = _malformed(self.uris[op[1]])[op[2]]
            msg_id = self.w.new_id()
            self.w.send({**msg, "id": msg_id})
            self.asked[msg_id] = (msg["method"], op[1], self.texts[op[1]], 0, 0, code)
        elif kind == "random":
            msg_id = self.w.new_id()
            self.w.send({"jsonrpc": "2.0", "id": msg_id, "method": op[1], "params": op[2]})
            self.asked[msg_id] = (op[1], 0, None, 0, 0, "any")
        elif kind == "junk":
            self.w.send_raw(op[1])
            self.anonymous += op[1] != b"\r\n"  # a blank line between messages is no error
        elif kind == "close" and self.texts[op[1]] is not None:
            self.w.close(self.uris[op[1]])
            self.texts[op[1]] = None

    def check(self) -> None:
        w = self.w
        enc = w.encoding
        # A last request: every answer before it has come once it has (one at a time).
        end = w.new_id()
        w.send({"jsonrpc": "2.0", "id": end, "method": "textDocument/documentSymbol",
                "params": {"textDocument": {"uri": "file:///fuzz/none.gp"}}})
        w.answer(end, timeout=60)
        for msg_id, (method, d, text, line, character, code) in self.asked.items():
            got = w.responses.get(msg_id, [])
            assert len(got) == 1, (msg_id, method, got)
            answer = got[0]
            if code == "any":  # one response, a result or an error: nothing more to say
                event("random params: " + ("error" if "error" in answer else "result"))
                continue
            if code is not None:
                assert answer.get("error", {}).get("code") == code, (method, answer)
                event(f"error {code}")
                continue
            assert "error" not in answer, (method, answer)
            found = answer["result"]
            if text is None:  # not open: an empty answer
                assert found in (None, [], {"isIncomplete": False, "items": []}), found
                continue
            lines = client_lines(text)
            for r in _ranges(found):
                assert in_document(r, lines, enc), (method, r, text[:200])
            if method.endswith("completion") and line < len(lines) \
                    and _no_completion_here(lines[line], character, enc):
                assert items(found) == [], (lines[line], character)
                event("completion where none may be")
            if method.endswith("formatting") and len(text) < 100_000:
                wanted = _fmt(text)
                if found:
                    (edit,) = found
                    a = to_offset(lines, text, edit["range"]["start"]["line"],
                                  edit["range"]["start"]["character"], enc)
                    b = to_offset(lines, text, edit["range"]["end"]["line"],
                                  edit["range"]["end"]["character"], enc)
                    assert text[:a] + edit["newText"] + text[b:] == wanted
                    event("formatted")
                else:
                    # (gpdsl fmt drops a byte-order mark, which the server's
                    # text, from the editor, does not have: the editor drops it.)
                    assert wanted is None or wanted == text \
                        or text.startswith("\ufeff"), (text, wanted)
        # The diagnostics: of each open document's latest version, inside its text.
        for d, text in enumerate(self.texts):
            if text is None:
                continue
            got = w.diagnostics(self.uris[d], self.versions[d])
            for diag in got["diagnostics"]:
                assert in_document(diag["range"], client_lines(text), enc), (diag, text[:200])
        w.drain(0.05)
        for d, text in enumerate(self.texts):
            if text is None:
                continue
            last = [m["params"] for m in w.notes if m["method"] ==
                    "textDocument/publishDiagnostics" and m["params"]["uri"] == self.uris[d]]
            assert last[-1].get("version") == self.versions[d]
            w.close(self.uris[d])
        codes = [m["error"]["code"] for m in w.anonymous[self.anonymous_before:]]
        assert len(codes) == self.anonymous and set(codes) <= {-32700}, codes
        assert w.popups() == []


@settings(max_examples=examples(100))
@given(encoding=st.sampled_from(ENCODINGS), first=st.one_of(WALKER_TEXTS, texts),
       script=st.lists(ops, min_size=1, max_size=12))
def test_fuzz_every_request_is_answered_inside_the_document(
        wires, encoding: str, first: str, script: list[tuple]) -> None:
    session = _Session(wires[encoding])
    session.set(0, first)  # document 0 is open; 1 and 2 only if the script opens them
    for op in script:
        session.run(op)
    session.check()


# --- the framing, in-process --------------------------------------------------------------

_SPELLINGS = [b"Content-Length: %d\r\n\r\n", b"content-length: %d\r\n\r\n",
              b"Content-Length:%d\r\n\r\n", b"Content-Length:  %d\r\n\r\n",
              b"Content-Length: %d\n\n", b"Content-Type: x\r\nContent-Length: %d\r\n\r\n",
              b"\r\nContent-Length: %d\r\n\r\n"]


@settings(max_examples=examples(500))
@given(st.lists(st.one_of(
    st.tuples(st.just("msg"), st.sampled_from(_SPELLINGS), st.binary(max_size=40)),
    # junk: lines that are no header, ended by a blank line (a block without a length)
    st.tuples(st.just("junk"), st.lists(st.from_regex(rb"[a-z][a-z ]{0,19}\r?\n", fullmatch=True),
                                         min_size=1, max_size=3).map(b"".join)),
), max_size=12))
def test_the_framing_reads_every_message_in_any_spelling_and_never_stops(parts) -> None:
    from gpdsl.lsp.protocol import read_message

    stream = io.BytesIO(b"".join(p[1] % len(p[2]) + p[2] if p[0] == "msg" else p[1] + b"\r\n"
                                 for p in parts))
    bodies, problems = [], 0
    for _ in range(100):
        body, problem, at_end = read_message(stream.readline, stream.read)
        problems += problem is not None
        if body is not None:
            bodies.append(body)
        if at_end:
            break
    else:
        raise AssertionError("read_message did not reach the end of the stream")
    assert bodies == [p[2] for p in parts if p[0] == "msg"]
    assert problems == sum(p[0] == "junk" for p in parts)


@settings(max_examples=examples(300))
@given(encoding=st.sampled_from(ENCODINGS), text=texts)
def test_positions_round_trip_on_the_clients_lines(encoding: str, text: str) -> None:
    """Every position of the client's document is one of gpdsl's and back; every
    one of gpdsl's (every character offset) is inside the client's document."""
    from gpdsl.lsp.server import Positions
    from gpdsl.lsp.tokens import Lines

    lines = Lines(text)
    pos = Positions(lines, encoding)
    ours = client_lines(text)
    assert pos.count() == len(ours)
    for n, line in enumerate(ours):
        character = 0
        for ch in [*line, None]:
            assert pos.to_client(*pos.from_client(n, character)) == (n, character)
            assert not pos.past_end(n, character)
            if ch is not None:
                character += units(ch, encoding)
        assert pos.past_end(n, character + 1)
    for offset in range(len(text) + 1):
        n, c = pos.to_client(*lines.position(offset))
        assert in_document({"start": {"line": n, "character": c},
                            "end": {"line": n, "character": c}}, ours, encoding)
