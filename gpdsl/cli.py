"""The ``gpdsl`` command line.

Every user mistake is a :class:`~gpdsl.errors.DslError`, printed as
``FILE:LINE:COL: error: MESSAGE`` with the source line and a caret; the exit
code is 1 and there is never a traceback. Usage errors exit 2 (argparse). A
fault of the machine (a full disk, a read-only folder) is one line saying what
happened and what to do, exit 1. Ctrl-C exits 130 and SIGTERM 143, each with
one line (:func:`gpdsl.console.signals_handled`).

Subcommands live next to what they drive (``gpdsl/evolution/command.py`` for
``evolve``, ...): each such module has ``register(subparsers)`` and keeps heavy
imports (numpy, pymunk) inside its handler, so ``gpdsl check`` starts fast.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import sys
from collections.abc import Sequence
from typing import Any

from gpdsl.console import (
    exit_code, fault_line, interruption, os_fault, report, seconds_arg, signals_handled,
    use_color,
)
from gpdsl.errors import DslError
from gpdsl.files import write_atomic
from gpdsl.syntax.parser import load, parse
from gpdsl.syntax.printer import WIDTH, format

# report, seconds_arg and use_color live in gpdsl.console (the subcommands use
# them too); they are re-exported here for scripts that imported them from the CLI.
__all__ = ["main", "build_parser", "report", "seconds_arg", "use_color"]

#: Modules that add subcommands; each has ``register(subparsers)``.
_COMMAND_MODULES = (
    "gpdsl.show.run",
    "gpdsl.evolution.command",
    "gpdsl.show.command",
    "gpdsl.experiment.command",
    "gpdsl.lsp.command",
)


def _check_paths(given: Sequence[str]) -> list[str]:
    """FILEs as given, a folder as every ``*.gp`` below it (sorted), ``-`` as is."""
    import os
    from pathlib import Path

    out: list[str] = []
    for path in given:
        if path != "-" and os.path.isdir(path):
            found = sorted(str(p) for p in Path(path).rglob("*.gp") if p.is_file())
            if not found:
                raise DslError("no .gp file in this folder", path, 0, 0)
            out += found
        else:
            out.append(path)
    return out


def _cmd_check(args: argparse.Namespace) -> int:
    # Every stage at once, as the language server reports them: what does not
    # parse is reported and set aside, and the rest is still checked and linted
    # (gpdsl.lsp.analysis.findings). Warnings (gpdsl.lint), like ruff's and
    # mypy's notes, never change the exit status, which says "well typed".
    import json

    from gpdsl.lsp.analysis import findings
    from gpdsl.syntax.parser import decode_source, read_source

    failed = 0
    warned = 0
    color = use_color(sys.stderr)
    records: list[dict[str, object]] = []
    paths = _check_paths(args.files)
    for path in paths:
        name = "<stdin>" if path == "-" else path
        try:
            text = (decode_source(sys.stdin.buffer.read(), name) if path == "-"
                    else read_source(path))
        except DslError as err:
            errors, found_warnings = err.errors, []
        else:
            found = findings(text, name)
            errors, found_warnings = found.errors, found.warnings
        if errors:
            failed += 1
        warned += len(found_warnings)
        if args.output_format == "json":
            records += [_record(e, "error") for e in errors]
            records += [_record(w, "warning") for w in found_warnings]
            continue
        for e in errors:
            report(_alone(e))
        for w in found_warnings:
            text = w.render()
            if color:  # as report() paints errors, in yellow
                head, _, rest = text.partition("\n")
                head = head.replace(": warning:", ": \x1b[1;33mwarning\x1b[0m:", 1)
                text = f"\x1b[1m{head}\x1b[0m" + ("\n" + rest if rest else "")
            print(text, file=sys.stderr)
    if args.output_format == "json":
        print(json.dumps(records, indent=2))
        return 1 if failed else 0
    noted = f", {warned} warning{'s' if warned != 1 else ''}" if warned else ""
    if failed:
        print(f"{failed} of {len(paths)} file(s) failed{noted}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"{len(paths)} file(s) ok{noted}")
    return 0


def _alone(e: DslError) -> DslError:
    """``e`` without the errors it carries (each is reported on its own)."""
    import copy

    one = copy.copy(e)
    one.others = []
    return one


def _record(d: object, severity: str) -> dict[str, object]:
    """A diagnostic for tools (``--output-format json``), as ruff's JSON has them:
    where it starts and ends (1-based; 0 when unknown), what it says."""
    return {"filename": getattr(d, "filename", None), "severity": severity,
            "line": getattr(d, "line", 0), "column": getattr(d, "column", 0),
            "end_line": getattr(d, "end_line", None),
            "end_column": getattr(d, "end_column", None),
            "message": getattr(d, "message", str(d))}


def _cmd_fmt(args: argparse.Namespace) -> int:
    status = 0
    changed = []
    for path in args.files:
        try:
            module = load(path)
            new = format(module, width=args.width)
            # Never write text the parser would not give back the same program.
            if parse(new, filename=path) != module:  # pragma: no cover - a printer bug
                raise DslError("formatting would change the program; file left as it was",
                               path, 1, 1)
        except DslError as err:
            report(err)
            status = 1
            continue
        old = module.source or ""
        if new == old:
            continue
        changed.append(path)
        if args.diff:
            sys.stdout.writelines(difflib.unified_diff(
                old.splitlines(keepends=True), new.splitlines(keepends=True),
                fromfile=f"{path} (original)", tofile=f"{path} (formatted)",
            ))
        if args.check:
            print(f"would reformat {path}", file=sys.stderr)
        elif not args.diff:
            write_atomic(path, new)
            print(f"reformatted {path}", file=sys.stderr)
    if (args.check or args.diff) and changed:
        status = 1
    return status


class _Parser(argparse.ArgumentParser):
    """argparse without abbreviations: ``--generation 3`` is an error with a
    "did you mean --generations?", never a silent ``--generations 3`` (nor, once
    another option starting so is added, a different run)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # ArgumentParser's
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        #: The subcommands' parsers, by name (the top-level parser's only).
        self.commands: dict[str, _Parser] = {}

    def unrecognized(self, extra: Sequence[str]) -> str:
        """The error for arguments none of this parser's options took."""
        flags = sorted(self._option_string_actions)
        hints = []
        for arg in extra:
            if arg.startswith("-"):
                close = difflib.get_close_matches(arg.split("=", 1)[0], flags, n=1)
                if close:
                    hints.append(f"{arg.split('=', 1)[0]}: did you mean {close[0]}?")
        message = f"unrecognized arguments: {' '.join(extra)}"
        return message + ("; " + "; ".join(hints) if hints else "")


def build_parser() -> _Parser:
    parser = _Parser(
        prog="gpdsl",
        description="A typed genetic-programming DSL for evolving physics-based creature "
                    "animations.",
    )
    from gpdsl import __version__

    parser.add_argument("--version", action="version", version=f"gpdsl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    parser.commands = sub.choices

    p = sub.add_parser("check", help="type-check files (exit 1 on any error)",
                       description="Parse, check and lint programs, reporting the errors "
                                   "of every stage at once.")
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="a .gp file, a folder (every .gp file below it), or - for "
                        "standard input")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing when all is well")
    p.add_argument("--output-format", choices=("text", "json"), default="text",
                   help="text (default): located messages with the source line; json: "
                        "one list of every error and warning on standard output, for tools")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("fmt", help="rewrite files in canonical form")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--check", action="store_true",
                   help="change nothing; exit 1 and name the files that would change")
    p.add_argument("--diff", action="store_true", help="change nothing; print the diff")
    p.add_argument("--width", type=int, default=WIDTH, help=f"line width (default {WIDTH})")
    p.set_defaults(func=_cmd_fmt)

    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name != name:
                raise
            continue
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; its exit code (see the module notes)."""
    with signals_handled():
        try:
            parser = build_parser()
            given = sys.argv[1:] if argv is None else list(argv)
            if not given:  # `gpdsl` alone: what it can do, not just "COMMAND required"
                parser.print_help(sys.stderr)
                return 2
            args, extra = parser.parse_known_args(given)
            if extra:
                # Said by the subcommand's parser, which knows its options.
                command = parser.commands.get(getattr(args, "command", None) or "", parser)
                if not isinstance(command, _Parser):  # pragma: no cover
                    command = parser
                command.error(command.unrecognized(extra))
            return int(args.func(args) or 0)
        except DslError as err:
            report(err)
            return 1
        except KeyboardInterrupt as err:
            print(interruption(err), file=sys.stderr)
            return exit_code(err)
        except BrokenPipeError:  # `gpdsl ... | head`
            return 0
        except OSError as err:  # a fault of the machine no command said better
            print(fault_line(*os_fault(err), "run the command again"), file=sys.stderr)
            return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
