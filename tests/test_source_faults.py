"""The language's rough edges of issue 11, through the command line: every fault
is a located diagnostic (never a traceback), and `gpdsl fmt` keeps its width.

The unit tests of each fault are in tests/test_parser.py (characters, size,
depth, numbers), tests/test_printer.py (the width) and tests/test_types.py
(a linear check); these run the same inputs through `gpdsl check` and `fmt`.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from gpdsl.cli import main
from gpdsl.syntax.parser import MAX_DEPTH

HEAD = ("creature c {\n    bone a (0.0, 0.0) -> (1.0, 0.0)\n    bone b (1.0, 0.0) -> (2.0, 0.0)\n"
        "    joint j a.end b.start\n    spring s a.mid b.mid\n}\n")
DEEP = 100_000

#: name -> (file contents, the diagnostic's first line after "FILE")
FAULTS: dict[str, tuple[bytes, str]] = {
    "form feed": (b"creature c {\f\n    bone b (0.0, 0.0) -> (0.0, 0.0)\n}\n",
                  ":1:13: error: form feed (U+000C) is not allowed"),
    "lone carriage return": (b"creature c {\r    bone b (0.0, 0.0) -> (0.0, 0.0)\n}\n",
                             ":1:13: error: carriage return not followed by a newline"),
    "line separator in a comment": (
        HEAD.encode() + "# one\u2028two\n".encode(), ":7:6: error: line separator (U+2028)"),
    "4.2 MB of é": (HEAD.encode() + ("# " + "é" * 2_100_000 + "\n").encode(),
                    ": error: file is too large (4,200,"),
    "100,000-deep if": ((HEAD + "controller k for c { s = " + "if true then 1 else " * DEEP
                         + "1 }\n").encode(), f":7:{26 + MAX_DEPTH * 20}: error: expression "
                                              "nested too deeply"),
    "100,000 **": ((HEAD + "controller k for c { s = " + "1 ** " * DEEP + "1 }\n").encode(),
                   f":7:{26 + MAX_DEPTH * 5 + 2}: error: expression nested too deeply"),
    "arabic-indic digits": ("creature c { bone b (١, 0) -> (٢, 0) }\n".encode(),
                            ":1:22: error: unexpected character '١' (U+0661"),
    "underflow": (b"creature c { bone b (1e-400, 0) -> (2, 0) }\n",
                  ":1:22: error: number 1e-400 is too small for a float"),
}


@pytest.mark.parametrize("name", list(FAULTS))
def test_every_fault_is_one_located_diagnostic(tmp_path: Path, capsys, name: str) -> None:
    data, first = FAULTS[name]
    path = tmp_path / "fault.gp"
    path.write_bytes(data)
    for cmd in (["check"], ["fmt", "--check"], ["fmt"]):
        assert main([*cmd, str(path)]) == 1  # an exception would fail the test here
        err = capsys.readouterr().err
        assert err.startswith(f"{path}{first}"), err[:300]
        assert "Traceback" not in err
    assert path.read_bytes() == data  # fmt left it alone


def test_the_issue_printf_example_through_the_installed_command(tmp_path: Path) -> None:
    # printf 'creature c {\f\n    bone b (0.0, 0.0) -> (0.0, 0.0)\n}\n' > f.gp; gpdsl check f.gp
    path = tmp_path / "f.gp"
    path.write_bytes(FAULTS["form feed"][0])
    proc = subprocess.run([sys.executable, "-m", "gpdsl.cli", "check", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert lines[0].startswith(f"{path}:1:13: error: form feed (U+000C)")
    assert lines[1:3] == ["    creature c {?", "    " + " " * 12 + "^"]


def test_fmt_writes_no_line_longer_than_88(tmp_path: Path) -> None:
    # The issue's example printed an 89-character "then ..." line.
    path = tmp_path / "k.gp"
    path.write_text(
        "creature c { bone b (0, 0) -> (1, 0) bone d (1, 0) -> (2, 0) joint j b.end d.start "
        "claw k b.end }\ncontroller q for c { k = if contact(b) then elevation(b) + elevation(b)"
        " + elevation(b) + elevation(b) > 1234567890.12345 else false }\n")
    assert main(["fmt", str(path)]) == 0
    text = path.read_text()
    assert max(len(line) for line in text.splitlines()) <= 88
    assert main(["fmt", "--check", str(path)]) == 0


def test_fmt_rewrites_crlf_files_with_newlines(tmp_path: Path) -> None:
    path = tmp_path / "crlf.gp"
    path.write_bytes(HEAD.replace("\n", "\r\n").encode())
    assert main(["check", str(path)]) == 0
    assert main(["fmt", "--check", str(path)]) == 1  # not canonical: it has \r
    assert main(["fmt", str(path)]) == 0
    assert path.read_bytes() == HEAD.encode()
