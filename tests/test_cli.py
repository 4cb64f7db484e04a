"""`gpdsl check` and `gpdsl fmt`: exit codes, diagnostics, no tracebacks."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gpdsl.cli import main

GOOD = """\
creature c {
    bone a (0.0, 0.0) -> (10.0, 0.0)
    bone b (10.0, 0.0) -> (20.0, 0.0)
    joint j a.end b.start
    spring s a.mid b.mid
}

controller k for c {
    s = angle(j) / 45.0
}
"""


@pytest.fixture
def good(tmp_path: Path) -> Path:
    path = tmp_path / "good.gp"
    path.write_text(GOOD)
    return path


def test_check_ok(good: Path, capsys) -> None:
    assert main(["check", str(good)]) == 0
    assert "1 file(s) ok" in capsys.readouterr().out


def test_check_reports_location_source_and_caret(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.gp"
    bad.write_text(GOOD.replace("angle(j) / 45.0", "angle(a) / 45.0"))
    assert main(["check", str(bad)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[0] == (f"{bad}:9:9: error: angle expects a joint of creature 'c', "
                      "found the bone 'a'")
    assert err[1] == "        s = angle(a) / 45.0"
    assert err[2] == "    " + " " * 8 + "^"


def test_check_many_files_counts_failures(good: Path, tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.gp"
    bad.write_text("creature")
    assert main(["check", str(good), str(bad)]) == 1
    assert "1 of 2 file(s) failed" in capsys.readouterr().err


def test_fmt_rewrites_to_canonical_form(tmp_path: Path) -> None:
    path = tmp_path / "messy.gp"
    path.write_text(GOOD.replace("    s = angle(j) / 45.0", "  s=angle(j)/45"))
    assert main(["fmt", "--check", str(path)]) == 1
    assert main(["fmt", str(path)]) == 0
    assert path.read_text() == GOOD
    assert main(["fmt", "--check", str(path)]) == 0


def test_fmt_check_names_files_and_changes_nothing(tmp_path: Path, good: Path, capsys) -> None:
    messy = tmp_path / "messy.gp"
    messy.write_text(GOOD.replace("(10.0, 0.0) ->", "(10, 0) ->"))
    before = messy.read_text()
    assert main(["fmt", "--check", str(good), str(messy)]) == 1
    err = capsys.readouterr().err
    assert f"would reformat {messy}" in err and str(good) not in err
    assert messy.read_text() == before


def test_fmt_diff_shows_the_change(tmp_path: Path, capsys) -> None:
    messy = tmp_path / "messy.gp"
    messy.write_text(GOOD.replace("(10.0, 0.0) ->", "(10, 0) ->"))
    assert main(["fmt", "--diff", str(messy)]) == 1
    out = capsys.readouterr().out
    assert "-    bone b (10, 0) -> (20.0, 0.0)" in out
    assert "+    bone b (10.0, 0.0) -> (20.0, 0.0)" in out


def test_fmt_refuses_bad_files_without_touching_them(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.gp"
    bad.write_text("creature c { bone }")
    assert main(["fmt", str(bad)]) == 1
    assert bad.read_text() == "creature c { bone }"
    assert "bad.gp:1:19: error: unexpected '}'; expected a name" in capsys.readouterr().err


def test_fmt_keeps_comments(tmp_path: Path) -> None:
    path = tmp_path / "c.gp"
    text = GOOD.replace("    s = angle(j) / 45.0", "    # why\n    s = angle(j) / 45.0  # how")
    path.write_text(text)
    assert main(["fmt", "--check", str(path)]) == 0


@pytest.mark.parametrize(
    "payload",
    [b"\xff\xfe\x00junk", b"(" * 100_000, os.urandom(2000), b"creature c { bone a (0, 0) -> (1e400, 0) }"],
    ids=["binary", "deep", "random", "huge-number"],
)
def test_cli_never_prints_a_traceback(tmp_path: Path, payload: bytes) -> None:
    path = tmp_path / "junk.gp"
    path.write_bytes(payload)
    for cmd in (["check"], ["fmt", "--check"]):
        proc = subprocess.run([sys.executable, "-m", "gpdsl.cli", *cmd, str(path)],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 1
        assert "Traceback" not in proc.stderr
        assert f"{path}:" in proc.stderr and ": error: " in proc.stderr


def test_help_lists_the_commands(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "check" in out and "fmt" in out


def test_console_script_is_installed() -> None:
    proc = subprocess.run(["gpdsl", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "fmt" in proc.stdout


def test_python_dash_m_gpdsl_is_the_command(good: Path, tmp_path: Path) -> None:
    # Editors given only an interpreter start `python -m gpdsl lsp`.
    ok = subprocess.run([sys.executable, "-m", "gpdsl", "check", str(good)],
                        capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert ok.returncode == 0 and ok.stdout.startswith("1 file(s) ok")
    bad = tmp_path / "bad.gp"
    bad.write_text(GOOD.replace("angle(j)", "angle(a)"))
    failed = subprocess.run([sys.executable, "-m", "gpdsl", "check", str(bad)],
                            capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert failed.returncode == 1
    assert failed.stderr.startswith(f"{bad}:9:9: error: angle expects a joint")
    assert "Traceback" not in failed.stderr
    usage = subprocess.run([sys.executable, "-m", "gpdsl", "lsp", "--help"],
                           capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert usage.returncode == 0 and usage.stdout.startswith("usage: gpdsl lsp")


@pytest.mark.parametrize(("argv", "hint"), [
    (["evolve", "{good}", "--generation", "3", "--out", "{tmp}/r"],
     "--generation: did you mean --generations?"),
    (["run", "{good}:k", "--jsn"], "--jsn: did you mean --json?"),
    (["run", "{good}:k", "--second=2"], "--second: did you mean --seconds?"),
    (["check", "{good}", "--quie"], "--quie: did you mean --quiet?"),
    (["fmt", "{good}", "--wid", "60"], "--wid: did you mean --width?"),
    (["experiment", "{tmp}/e.toml", "--paralel", "2"], "--paralel: did you mean --parallel?"),
])
def test_an_option_prefix_is_refused_with_the_option_it_may_mean(
        argv: list[str], hint: str, good: Path, tmp_path: Path, capsys) -> None:
    """argparse's abbreviations are off: a prefix never silently runs as the option."""
    argv = [a.format(good=good, tmp=tmp_path) for a in argv]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"gpdsl {argv[0]}: error: unrecognized arguments:" in err and hint in err
    assert "Traceback" not in err and not (tmp_path / "r").exists()


def test_an_unknown_experiment_key_or_option_gets_a_did_you_mean(tmp_path: Path) -> None:
    from gpdsl.experiment.spec import ExperimentError, parse_experiment

    creature = tmp_path / "c.gp"
    creature.write_text(GOOD)
    base = 'creatures = ["c.gp"]\nseeds = 2\nthreshold = 1.0\n'
    with pytest.raises(ExperimentError, match=r"unknown key\(s\) baseline \(did you mean "
                                              r"'baselines'\?\)"):
        parse_experiment(base + 'baseline = ["k"]\n[configs.a]\n', tmp_path / "e.toml")
    with pytest.raises(ExperimentError, match=r"unknown option 'generation' \(did you mean "
                                              r"'generations'\?\)"):
        parse_experiment(base + "[configs.a]\ngeneration = 3\n", tmp_path / "e.toml")


BROKEN = GOOD + """
sequence q for c {
    s.contract x.grip
}

controller m for c {
    s = angle(zz) / 45.0
}
"""


def test_check_reports_the_errors_of_every_stage_at_once(tmp_path: Path, capsys) -> None:
    """Issue 19, item 6: a bad command in a sequence (a parse-stage error) no longer
    hides an unknown joint in a controller (a type error)."""
    path = tmp_path / "broken.gp"
    path.write_text(BROKEN)
    assert main(["check", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}:13:16: error: 'x' is not an active component of creature 'c'" in err
    assert f"{path}:17:9: error: angle expects a joint of creature 'c', found unknown " \
           "name 'zz'" in err
    # Warnings of a file with errors are shown too, as the language server shows them.
    assert err.rstrip().endswith("1 of 1 file(s) failed, 1 warning")


def test_check_takes_folders_and_standard_input(tmp_path: Path, good: Path, capsys,
                                                monkeypatch) -> None:
    (tmp_path / "deep" / "er").mkdir(parents=True)
    (tmp_path / "deep" / "er" / "broken.gp").write_text(BROKEN)
    (tmp_path / "deep" / "notes.txt").write_text("not a program")
    assert main(["check", str(tmp_path)]) == 1
    assert "1 of 2 file(s) failed" in capsys.readouterr().err  # good.gp and broken.gp
    (tmp_path / "empty").mkdir()
    assert main(["check", str(tmp_path / "empty")]) == 1
    assert "no .gp file in this folder" in capsys.readouterr().err
    done = subprocess.run([sys.executable, "-m", "gpdsl", "check", "-"], input=BROKEN,
                          capture_output=True, text=True)
    assert done.returncode == 1 and "<stdin>:17:9: error: angle expects a joint" in \
        done.stderr
    done = subprocess.run([sys.executable, "-m", "gpdsl", "check", "-", "-q"], input=GOOD,
                          capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout == "" and "error" not in done.stderr


def test_check_output_format_json_lists_every_diagnostic(tmp_path: Path, capsys) -> None:
    path = tmp_path / "broken.gp"
    path.write_text(BROKEN)
    assert main(["check", "--output-format", "json", str(path)]) == 1
    out = capsys.readouterr()
    records = json.loads(out.out)
    assert out.err == ""
    assert [(r["severity"], r["line"], r["column"]) for r in records
            if r["severity"] == "error"] == [("error", 13, 16), ("error", 17, 9)]
    assert all(r["filename"] == str(path) and r["message"] for r in records)
    assert records[1]["end_line"] == 17 and records[1]["end_column"] > 9
    good = tmp_path / "good.gp"
    good.write_text(GOOD.replace("spring s a.mid b.mid", "spring s a.start b.end"))
    assert main(["check", "--output-format", "json", str(good)]) == 0
    assert all(r["severity"] == "warning" for r in json.loads(capsys.readouterr().out))
