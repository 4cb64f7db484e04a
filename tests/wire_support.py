"""A raw JSON-RPC client for ``gpdsl lsp``: the real process, its real stdin and stdout.

pytest-lsp's client (tests/test_lsp.py) only sends well-formed messages; this
one sends bytes, so a test can send a header spelled ``content-length:``, a
position with line -1 or a request after ``shutdown``, and see exactly what
comes back. A reader thread splits the server's output into messages (the
server's own framing is strict: ``Content-Length: N\\r\\n...\\r\\n\\r\\n``); every
wait is bounded, so a server that does not answer fails the test instead of
hanging it.
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

GPDSL = shutil.which("gpdsl", path=os.path.dirname(sys.executable)) or "gpdsl"


class NoAnswer(AssertionError):
    """The server did not send what was waited for in time."""


class Wire:
    """One server process and what it has sent, in order."""

    def __init__(self, encoding: str | None = "utf-16", timeout: float = 20.0) -> None:
        self.timeout = timeout
        self.stderr = tempfile.TemporaryFile()
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([GPDSL, "lsp"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.stderr, env=env)
        self.inbox: queue.Queue[dict[str, Any] | None] = queue.Queue()
        #: every message the server sent that was not a response to us, in order
        self.notes: list[dict[str, Any]] = []
        self.responses: dict[Any, list[dict[str, Any]]] = {}
        #: responses with id null (parse errors, invalid requests without an id)
        self.anonymous: list[dict[str, Any]] = []
        self._next = 0
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.encoding = "utf-16"
        if encoding is not None:
            caps: dict[str, Any] = {
                "general": {"positionEncodings": [encoding]},
                "textDocument": {"documentSymbol": {"hierarchicalDocumentSymbolSupport": True},
                                 "hover": {"contentFormat": ["markdown"]}}}
            result = self.request("initialize", {"processId": None, "rootUri": None,
                                                 "capabilities": caps})["result"]
            self.encoding = result["capabilities"].get("positionEncoding", "utf-16")
            self.notify("initialized", {})

    # --- the wire ---------------------------------------------------------------------
    def _read(self) -> None:
        out = self.proc.stdout
        assert out is not None
        while True:
            length = None
            while True:
                line = out.readline()
                if not line:
                    self.inbox.put(None)
                    return
                if line in (b"\r\n", b"\n"):
                    break
                name, _, value = line.decode("ascii").partition(":")
                if name.strip().lower() == "content-length":
                    length = int(value.strip())
            assert length is not None, "the server sent a header block without a length"
            body = out.read(length)
            if len(body) < length:
                self.inbox.put(None)
                return
            self.inbox.put(json.loads(body))

    def _pump(self, deadline: float) -> bool:
        """Take one message off the inbox (False if none came before the deadline)."""
        try:
            msg = self.inbox.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            return False
        if msg is None:
            raise NoAnswer(f"the server closed its output; stderr: {self.err()[-2000:]}")
        if "method" in msg:
            self.notes.append(msg)
            if "id" in msg:  # a request of the server's (none expected): answer it
                self.send({"jsonrpc": "2.0", "id": msg["id"], "result": None})
        elif msg.get("id") is None:
            self.anonymous.append(msg)
        else:
            self.responses.setdefault(msg["id"], []).append(msg)
        return True

    def err(self) -> str:
        self.stderr.seek(0)
        return self.stderr.read().decode("utf-8", "replace")

    def send_raw(self, data: bytes) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(data)
        self.proc.stdin.flush()

    def send(self, message: Any) -> None:
        body = json.dumps(message).encode("utf-8")
        self.send_raw(b"Content-Length: %d\r\n\r\n" % len(body) + body)

    def new_id(self) -> int:
        self._next += 1
        return self._next

    def notify(self, method: str, params: Any = None) -> None:
        msg: dict[str, Any] = {"jsonrpc": "2.0", "method": method}
        if params is not None:
            msg["params"] = params
        self.send(msg)

    def answer(self, msg_id: Any, timeout: float | None = None) -> dict[str, Any]:
        """The response to ``msg_id`` (waits for it)."""
        deadline = time.monotonic() + (timeout or self.timeout)
        while msg_id not in self.responses:
            if not self._pump(deadline):
                raise NoAnswer(f"no response to request {msg_id!r}")
        return self.responses[msg_id][0]

    def request(self, method: str, params: Any = None, **extra: Any) -> dict[str, Any]:
        msg_id = self.new_id()
        msg: dict[str, Any] = {"jsonrpc": "2.0", "id": msg_id, "method": method}
        if params is not None:
            msg["params"] = params
        msg.update(extra)
        self.send(msg)
        return self.answer(msg_id)

    def drain(self, seconds: float) -> None:
        """Take in everything the server sends for ``seconds``."""
        deadline = time.monotonic() + seconds
        while self._pump(deadline):
            pass

    def wait_note(self, pred: Any, timeout: float | None = None) -> dict[str, Any]:
        """The first notification (new or already received) that ``pred`` accepts."""
        deadline = time.monotonic() + (timeout or self.timeout)
        seen = 0
        while True:
            for m in self.notes[seen:]:
                if pred(m):
                    return m
            seen = len(self.notes)
            if not self._pump(deadline):
                raise NoAnswer("no such notification")

    # --- documents ------------------------------------------------------------------
    def open(self, uri: str, text: str, version: int = 1) -> None:
        self.notify("textDocument/didOpen", {"textDocument": {
            "uri": uri, "languageId": "gpdsl", "version": version, "text": text}})

    def change(self, uri: str, text: str, version: int) -> None:
        self.notify("textDocument/didChange", {
            "textDocument": {"uri": uri, "version": version},
            "contentChanges": [{"text": text}]})

    def close(self, uri: str) -> None:
        self.notify("textDocument/didClose", {"textDocument": {"uri": uri}})

    def diagnostics(self, uri: str, version: int | None) -> dict[str, Any]:
        """The publishDiagnostics of ``uri`` at ``version`` (waits for it)."""
        return self.wait_note(lambda m: m["method"] == "textDocument/publishDiagnostics"
                              and m["params"]["uri"] == uri
                              and m["params"].get("version") == version)["params"]

    def at(self, method: str, uri: str, line: int, character: int, **more: Any) -> Any:
        return self.request(method, {"textDocument": {"uri": uri},
                                     "position": {"line": line, "character": character},
                                     **more})

    def popups(self) -> list[dict[str, Any]]:
        return [m for m in self.notes if m["method"] == "window/showMessage"]

    def stop(self) -> int:
        """shutdown, exit, and the process's exit code."""
        try:
            if self.proc.poll() is None:
                self.request("shutdown")
                self.notify("exit")
            return self.proc.wait(timeout=10)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            self.stderr.close()


def client_lines(text: str) -> list[str]:
    """The document's lines as the protocol counts them (breaks at \\r\\n, \\r, \\n)."""
    return re.split(r"\r\n|\r|\n", text)


def units(s: str, encoding: str) -> int:
    """How long ``s`` is in the client's position encoding."""
    if encoding == "utf-8":
        return len(s.encode("utf-8", "surrogatepass"))
    if encoding == "utf-32":
        return len(s)
    return len(s.encode("utf-16-le", "surrogatepass")) // 2


def on_boundary(line: str, character: int, encoding: str) -> bool:
    """True if ``character`` falls between two characters of ``line`` (or at an
    end), not inside one nor past the line."""
    if encoding == "utf-32" or line.isascii():
        return 0 <= character <= len(line)
    n = 0
    for ch in line:
        if n >= character:
            break
        n += units(ch, encoding)
    return n == character


def in_document(rng: dict[str, Any], lines: list[str], encoding: str) -> bool:
    """True if both ends of an LSP range are positions of the document: a line
    that exists, a character at a character boundary no further than its end."""
    for end in ("start", "end"):
        p = rng[end]
        if not 0 <= p["line"] < len(lines):
            return False
        if not on_boundary(lines[p["line"]], p["character"], encoding):
            return False
    s, e = rng["start"], rng["end"]
    return (s["line"], s["character"]) <= (e["line"], e["character"])


def to_offset(lines: list[str], text: str, line: int, character: int, encoding: str) -> int:
    """The client's position as an offset in ``text`` (for applying edits)."""
    offset = 0
    for n in range(line):
        offset += len(lines[n])
        offset += 2 if text.startswith("\r\n", offset) else 1
    units_seen = 0
    k = 0
    for ch in lines[line]:
        if units_seen >= character:
            break
        units_seen += units(ch, encoding)
        k += 1
    return offset + k
