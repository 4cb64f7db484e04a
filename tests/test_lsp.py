"""``gpdsl lsp``: the real server process, driven end to end by pytest-lsp's client.

One server serves the whole module (each test opens its own document), so the
file costs one process start. The pure layer under it (:mod:`gpdsl.lsp.analysis`
and the lookups) is also fuzzed in-process: no text crashes it.
"""

from __future__ import annotations

import asyncio
import os
import shutil
import sys
from pathlib import Path

import pytest
import pytest_lsp
from hypothesis import given, settings
from hypothesis import strategies as st
from lsprotocol import types as T
from pytest_lsp import ClientServerConfig, LanguageClient

from gpdsl.cli import main
from gpdsl.lsp.analysis import analyse
from gpdsl.lsp.completion import complete
from gpdsl.lsp.hover import hover
from gpdsl.lsp.navigation import definition, references, symbols
from tests.conftest import examples
from tests.test_lint import INCHWORM

ROOT = Path(__file__).resolve().parent.parent
CREATURES = ROOT / "creatures"
WALKER = (CREATURES / "walker.gp").read_text(encoding="utf-8")

# The console script beside this interpreter (gpdsl has no __main__ module).
GPDSL = shutil.which("gpdsl", path=os.path.dirname(sys.executable)) or "gpdsl"

CAPABILITIES = T.ClientCapabilities(
    general=T.GeneralClientCapabilities(position_encodings=[T.PositionEncodingKind.Utf16]),
    text_document=T.TextDocumentClientCapabilities(
        hover=T.HoverClientCapabilities(
            content_format=[T.MarkupKind.Markdown, T.MarkupKind.PlainText]),
        document_symbol=T.DocumentSymbolClientCapabilities(
            hierarchical_document_symbol_support=True),
        completion=T.CompletionClientCapabilities(
            completion_item=T.ClientCompletionItemOptions(snippet_support=False)),
    ),
)

aio = pytest.mark.asyncio(loop_scope="module")
#: What the server said it can do, at initialize.
SERVER: list[T.ServerCapabilities] = []
OPTIONS = T.FormattingOptions(tab_size=4, insert_spaces=True)


#: Every publishDiagnostics the client has received, in order.
PUBLISHED: list[T.PublishDiagnosticsParams] = []


def _record(client: LanguageClient) -> None:
    """Append every publishDiagnostics to PUBLISHED: pytest-lsp resolves a
    notification's waiter, whose callback registers the next one, before it
    handles the notification, so none is missed."""
    def wait() -> None:
        client.protocol.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS) \
            .add_done_callback(got)

    def got(future) -> None:
        if not future.cancelled() and future.exception() is None:  # else: the end
            PUBLISHED.append(future.result())
            wait()
    wait()


@pytest_lsp.fixture(scope="module",
                    config=ClientServerConfig(server_command=[GPDSL, "lsp", "--stdio"]))
async def client(lsp_client: LanguageClient):
    _record(lsp_client)
    result = await lsp_client.initialize_session(T.InitializeParams(capabilities=CAPABILITIES))
    SERVER.append(result.capabilities)
    yield
    await lsp_client.shutdown_session()


# --- helpers ------------------------------------------------------------------------------

_opened = 0


async def published(uri: str, version: int) -> T.PublishDiagnosticsParams:
    """Wait for the diagnostics of version ``version`` of ``uri``."""
    for _ in range(6000):  # a minute: the server debounces, then analyses
        found = [p for p in PUBLISHED if p.uri == uri and p.version == version]
        if found:
            return found[-1]
        await asyncio.sleep(0.01)
    raise AssertionError(f"no diagnostics for version {version} of {uri}")


def new_uri() -> str:
    global _opened
    _opened += 1
    return f"file:///lsp-test/doc{_opened}.gp"


async def open_doc(client: LanguageClient, text: str) -> str:
    """Open ``text`` as a new document; its diagnostics are then in client.diagnostics."""
    uri = new_uri()
    client.text_document_did_open(T.DidOpenTextDocumentParams(
        T.TextDocumentItem(uri=uri, language_id="gpdsl", version=1, text=text)))
    await published(uri, 1)
    return uri


def send_change(client: LanguageClient, uri: str, version: int, text: str) -> None:
    client.text_document_did_change(T.DidChangeTextDocumentParams(
        T.VersionedTextDocumentIdentifier(uri=uri, version=version),
        [T.TextDocumentContentChangeWholeDocument(text=text)]))


async def change_doc(client: LanguageClient, uri: str, version: int, text: str) -> None:
    send_change(client, uri, version, text)
    await published(uri, version)


def at(text: str, needle: str, offset: int = 0, nth: int = 0) -> T.Position:
    """The position of the ``nth`` occurrence of ``needle`` in ``text``, plus ``offset``."""
    i = -1
    for _ in range(nth + 1):
        i = text.index(needle, i + 1)
    i += offset
    before = text[:i]
    return T.Position(line=before.count("\n"), character=i - (before.rfind("\n") + 1))


def rng(a: tuple[int, int], b: tuple[int, int]) -> T.Range:
    return T.Range(start=T.Position(*a), end=T.Position(*b))


def doc_id(uri: str) -> T.TextDocumentIdentifier:
    return T.TextDocumentIdentifier(uri=uri)


async def hover_text(client: LanguageClient, uri: str, pos: T.Position) -> str:
    found = await client.text_document_hover_async(
        T.HoverParams(text_document=doc_id(uri), position=pos))
    assert found is not None
    return found.contents.value


async def labels(client: LanguageClient, uri: str, pos: T.Position) -> list[str]:
    found = await client.text_document_completion_async(
        T.CompletionParams(text_document=doc_id(uri), position=pos))
    items = found.items if isinstance(found, T.CompletionList) else found or []
    return [i.label for i in items]


# --- diagnostics ------------------------------------------------------------------------

@aio
async def test_the_example_creatures_have_no_diagnostics(client: LanguageClient) -> None:
    for path in sorted(CREATURES.glob("*.gp")):
        uri = await open_doc(client, path.read_text(encoding="utf-8"))
        assert list(client.diagnostics[uri]) == [], path.name


@aio
async def test_a_type_error_has_its_range_and_the_checkers_message(
        client: LanguageClient) -> None:
    text = WALKER.replace("fl = if angle(fl_hip)", "fl = if angle(front_left)")
    uri = await open_doc(client, text)
    (d,) = client.diagnostics[uri]
    assert d.message == ("angle expects a joint of creature 'walker', found the bone "
                         "'front_left'")
    assert d.severity == T.DiagnosticSeverity.Error
    # The README's 30:13 (1-based), the whole sensor reading underlined.
    assert d.range == rng((29, 12), (29, 29))


@pytest.mark.parametrize("old, new, tree", [
    ("fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0", "fl = angle(fl_hip) < -90.0",
     "angle(fl_hip) < -90.0"),
    ("fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0", "fl = not true", "not true"),
    ("fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0",
     "fl = if true then true else false", "if true then true else false"),
    ("fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0", "fl = (1.0 < 2.0)", "(1.0 < 2.0)"),
    ("fl_foot = angle(fl_hip) >= -90.0", "fl_foot = 2.0 * angle(fl_hip) - 1.0",
     "2.0 * angle(fl_hip) - 1.0"),
    ("fl_foot = angle(fl_hip) >= -90.0", "fl_foot = sin((1.0)) - -(2.0)",
     "sin((1.0)) - -(2.0)"),
])
def test_a_type_error_covers_the_whole_tree(old: str, new: str, tree: str) -> None:
    text = WALKER.replace(old, new)
    (d,) = analyse(text).diagnostics
    assert d.source == "type" and "tree" in d.message
    lines = text.split("\n")
    s = d.span
    assert s.line == s.end_line and lines[s.line][s.col:s.end_col] == tree


@aio
async def test_a_file_that_does_not_parse_still_has_its_other_declarations_checked(
        client: LanguageClient) -> None:
    text = WALKER.replace("controller trot for walker every 0.4 {",
                          "controller trot for walker every 0.4") \
        .replace("fr_foot.release bl_foot.release", "fr_foot.relax bl_foot.release")
    uri = await open_doc(client, text)
    syntax, command = client.diagnostics[uri]
    assert syntax.message == "unexpected name 'fl'"
    assert syntax.range == rng((29, 4), (29, 6))
    assert syntax.severity == T.DiagnosticSeverity.Error
    # The sequence after the broken controller is still checked.
    assert command.message == ("claw 'fr_foot' has no state 'relax'; did you mean 'release'? "
                               "(its states: grip, release)")
    assert command.range == rng((42, 4), (42, 17))  # the whole command fr_foot.relax


@aio
async def test_an_open_declaration_is_blamed_not_the_next_one(client: LanguageClient) -> None:
    text = WALKER.replace("back_right.end\n}", "back_right.end\n")  # no closing brace
    uri = await open_doc(client, text)
    (d,) = client.diagnostics[uri]
    assert d.message == "expected '}' to close creature 'walker' before 'controller'"
    assert d.range == rng((28, 0), (28, 10))


@aio
async def test_an_open_controller_or_sequence_is_blamed_and_the_rest_checked(
        client: LanguageClient) -> None:
    # trot's "}" missing: one error, at the keyword of the declaration after it,
    # and the sequence after it still checked; no error at the end of the file
    text = WALKER.replace("bl_foot = angle(fl_hip) < -90.0\n}", "bl_foot = angle(fl_hip) < -90.0\n") \
        .replace("fr_foot.release bl_foot.release", "fr_foot.relax bl_foot.release")
    uri = await open_doc(client, text)
    syntax, command = client.diagnostics[uri]
    assert syntax.message == "expected '}' to close controller 'trot' before 'sequence'"
    assert syntax.range == rng((41, 0), (41, 8))
    assert command.message.startswith("claw 'fr_foot' has no state 'relax'")
    # march's "}" missing, a controller after it: that controller is checked
    text = WALKER.replace("bl.contract\n}", "bl.contract\n") + \
        "\ncontroller sway for walker {\n    fl = true\n}\n"
    uri = await open_doc(client, text)
    found = client.diagnostics[uri]
    assert [d.message.split(" (")[0] for d in found] == [
        "expected '}' to close sequence 'march' before 'controller'",
        ("controller 'sway' gives no tree for claw 'fl_foot', claw 'fr_foot', claw 'bl_foot', "
         "claw 'br_foot', angular spring 'fr', angular spring 'bl', angular spring 'br'; every "
         "active component needs exactly one"),
        "angular spring 'fl' takes a Num tree"]
    assert found[0].range == rng((51, 0), (51, 10))
    assert found[2].range == rng((79, 9), (79, 13))  # true
    # the last declaration left open: one error, at the end of the file
    uri = await open_doc(client, WALKER[:WALKER.rstrip().rfind("}")])
    (d,) = client.diagnostics[uri]
    assert d.message == "expected '}' to close controller 'bound' at the end of the file"


@aio
async def test_lint_warnings_are_warnings(client: LanguageClient) -> None:
    uri = await open_doc(client, INCHWORM)
    found = client.diagnostics[uri]
    assert [d.severity for d in found] == [T.DiagnosticSeverity.Warning] * 2
    front = found[0]
    assert front.message.startswith("spring 'front' spans the joint 'neck' in a straight line")
    # the whole declaration of the spring warned about
    assert front.range == rng((6, 4), (6, 50))
    flat = "creature flat {\n    bone a (0.0, 0.0) -> (10.0, 0.0)\n}\n"
    uri = await open_doc(client, flat)
    (d,) = client.diagnostics[uri]
    assert d.severity == T.DiagnosticSeverity.Warning
    assert d.range == rng((0, 0), (0, 13))  # a creature's: its header, not its body


@aio
async def test_diagnostics_follow_changes_and_clear_when_fixed(client: LanguageClient) -> None:
    # The whole text on every change (see gpdsl/lsp/server.py for why).
    assert SERVER[0].text_document_sync.change == T.TextDocumentSyncKind.Full
    uri = await open_doc(client, WALKER)
    assert list(client.diagnostics[uri]) == []
    await change_doc(client, uri, 2, WALKER.replace("every 0.4 {", "every 0.4 {{"))
    (d,) = client.diagnostics[uri]
    assert d.message == "unexpected '{'; expected '}' or a name"
    assert d.range == rng((28, 38), (28, 39))
    await change_doc(client, uri, 3, WALKER)  # fixed: the error goes away
    assert list(client.diagnostics[uri]) == []


@aio
async def test_a_burst_of_changes_is_analysed_once_for_its_last_version(
        client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    before = len(PUBLISHED)
    versions = range(2, 12)
    for v in versions:  # ten quick edits, as typing sends them
        send_change(client, uri, v, WALKER.replace("fr_foot.release bl_foot",
                                                   f"fr_foot.relax{v} bl_foot")
                    .replace("controller trot ", f"controller trot{v} "))
    # a request in the middle of the burst is about the newest text
    text = await hover_text(client, uri, at(WALKER, "trot for", 1))
    assert text.startswith("controller `trot11` for creature `walker`")
    last = await published(uri, versions[-1])
    assert last.diagnostics[0].message.startswith("claw 'fr_foot' has no state 'relax11'")
    await asyncio.sleep(1.0)  # room for any late publication
    mine = [p.version for p in PUBLISHED[before:] if p.uri == uri]
    # one publication (at most one per pause in the burst), never of a version
    # replaced before it was published: debounced, not one per change
    assert mine == sorted(set(mine)) and mine[-1] == versions[-1]
    assert len(mine) < len(versions)


# --- formatting ---------------------------------------------------------------------------

UGLY = """\
# a comment before the creature
creature   worm {   bone a (0, 0)->(10,0)   # the first bone
  bone b (10.0,0.0) -> (20.0, 5.0)
joint j a.end b.start
    spring s a.mid b.mid }
controller c for worm { s = if angle(j)<1 then 2 else -(2.0) }
"""


@aio
async def test_formatting_is_what_gpdsl_fmt_writes(client: LanguageClient,
                                                    tmp_path: Path) -> None:
    uri = await open_doc(client, UGLY)
    edits = await client.text_document_formatting_async(
        T.DocumentFormattingParams(text_document=doc_id(uri), options=OPTIONS))
    (edit,) = edits
    assert edit.range.start == T.Position(0, 0)
    assert edit.range.end == T.Position(UGLY.count("\n"), 0)
    path = tmp_path / "ugly.gp"
    path.write_text(UGLY, encoding="utf-8")
    assert main(["fmt", str(path)]) == 0
    assert edit.new_text == path.read_text(encoding="utf-8")
    assert "# the first bone" in edit.new_text and "# a comment before" in edit.new_text


@aio
async def test_a_document_that_does_not_parse_gets_no_edits(client: LanguageClient) -> None:
    uri = await open_doc(client, UGLY.replace("}", "", 1))
    edits = await client.text_document_formatting_async(
        T.DocumentFormattingParams(text_document=doc_id(uri), options=OPTIONS))
    assert not edits
    canonical = await open_doc(client, WALKER)  # already canonical: nothing to do
    edits = await client.text_document_formatting_async(
        T.DocumentFormattingParams(text_document=doc_id(canonical), options=OPTIONS))
    assert not edits


# --- hover --------------------------------------------------------------------------------

@aio
async def test_hover_gives_an_expressions_type(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    found = await client.text_document_hover_async(
        T.HoverParams(text_document=doc_id(uri), position=at(WALKER, "< -90.0")))
    assert found.contents.value.startswith("expression : `Bool`")
    assert "angle(fl_hip) < -90.0" in found.contents.value
    assert found.range == rng((29, 12), (29, 33))
    num = await hover_text(client, uri, at(WALKER, "2.0 else -2.0", 1))
    assert num.startswith("expression : `Num`") and "```gp\n2.0\n```" in num
    whole = await hover_text(client, uri, at(WALKER, "if angle(fl_hip)"))
    assert whole.startswith("expression : `Num`")
    assert "the tree of `fl` in controller `trot`" in whole


@aio
async def test_hover_names_a_part_and_shows_its_declaration(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    text = await hover_text(client, uri, at(WALKER, "fl_hip) <", 2))
    assert text.startswith("joint `fl_hip` of creature `walker`")
    assert "```gp\njoint fl_hip back.end front_left.start\n```" in text
    text = await hover_text(client, uri, at(WALKER, "fl_foot = ", 3))
    assert text.startswith("claw `fl_foot` of creature `walker`")
    text = await hover_text(client, uri, at(WALKER, "walker every"))
    assert text.startswith("creature `walker`")


@aio
async def test_hover_on_a_sequence_command_gives_its_op_code(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    text = await hover_text(client, uri, at(WALKER, "fl.contract", 4))
    # walker's op-codes: 4 claws (0-7), then the angular springs fl (8-10), ...
    assert text.startswith(
        "op-code 8 (Figure 6.1's command 9): angular spring `fl` → contract")
    crank = (CREATURES / "crank.gp").read_text(encoding="utf-8")
    uri = await open_doc(client, crank)
    text = await hover_text(client, uri, at(crank, "nop kick"))
    assert text.startswith("`nop`: the \"nothing\" op-code, stored as 6")


@aio
async def test_hover_says_what_a_sensor_or_keyword_is(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    text = await hover_text(client, uri, at(WALKER, "angle(fl_hip) <", 1))
    assert "sensor `angle(joint) : Num`" in text
    text = await hover_text(client, uri, at(WALKER, "angular fl "))
    assert text.startswith("`angular`: `angular NAME JOINT`")


@aio
async def test_hover_is_nothing_away_from_a_token(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    for pos in (T.Position(line=29, character=200), T.Position(line=29, character=2),
                T.Position(line=24, character=0), T.Position(line=900, character=0)):
        found = await client.text_document_hover_async(
            T.HoverParams(text_document=doc_id(uri), position=pos))
        assert found is None, pos
    # just after the line's last token is still touching it
    found = await client.text_document_hover_async(
        T.HoverParams(text_document=doc_id(uri), position=T.Position(line=29, character=52)))
    assert found is not None


@aio
async def test_hover_on_a_bone_point_and_a_control_period(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    found = await client.text_document_hover_async(T.HoverParams(
        text_document=doc_id(uri), position=at(WALKER, "back.end front_left", 6)))
    assert found.contents.value == "`back.end`: the end of bone `back`, drawn at (80.0, 32.0)"
    assert found.range == rng((10, 21), (10, 25))  # ".end"
    text = await hover_text(client, uri, at(WALKER, "back.start back_left", 5))
    assert text.startswith("`back.start`: the start of bone `back`")
    text = await hover_text(client, uri, at(WALKER, "back.end front_left"))
    assert text.startswith("bone `back` of creature `walker`")  # the name: the bone
    text = await hover_text(client, uri, at(WALKER, "0.4 {", 1))
    assert text == ("`0.4`: the control period in seconds: the trees of controller "
                    "`trot` are read every 0.4 s")
    text = await hover_text(client, uri, at(WALKER, "0.05 {"))
    assert text.endswith("sequence `march` plays its next command every 0.05 s")


# --- definition and references --------------------------------------------------------------

TWO = WALKER + """
creature other {
    bone fr_foot (0.0, 0.0) -> (10.0, 0.0)
    bone b (10.0, 0.0) -> (20.0, 0.0)
    joint j fr_foot.end b.start
    angular a j
}

controller other_c for other {
    a = elevation(fr_foot)
}
"""


@aio
async def test_definition_and_references_across_creature_controller_and_sequence(
        client: LanguageClient) -> None:
    uri = await open_doc(client, TWO)
    assert list(client.diagnostics[uri]) == []
    declared = rng((20, 9), (20, 16))  # claw fr_foot front_right.end
    for use in (at(TWO, "fr_foot = "), at(TWO, "fr_foot.release", 3)):
        found = await client.text_document_definition_async(
            T.DefinitionParams(text_document=doc_id(uri), position=use))
        found = found[0] if isinstance(found, list) else found
        assert found.uri == uri and found.range == declared
    refs = await client.text_document_references_async(T.ReferenceParams(
        text_document=doc_id(uri), position=at(TWO, "fr_foot front_right"),
        context=T.ReferenceContext(include_declaration=True)))
    lines = [r.range.start.line for r in refs]
    # its declaration, its tree in trot, its two commands in march and its trees
    # in pace and bound; not the bone of creature 'other' that has the same name
    assert lines == [20, 35, 42, 43, 58, 73]
    assert all(r.range.end.character - r.range.start.character == 7 for r in refs)
    other = await client.text_document_references_async(T.ReferenceParams(
        text_document=doc_id(uri), position=at(TWO, "elevation(fr_foot)", 10),
        context=T.ReferenceContext(include_declaration=False)))
    line = TWO.count("\n", 0, TWO.index("joint j"))
    assert [r.range.start.line for r in other] == [line, line + 5]  # the joint, the sensor
    creature = await client.text_document_references_async(T.ReferenceParams(
        text_document=doc_id(uri), position=at(TWO, "creature walker", 9),
        context=T.ReferenceContext(include_declaration=True)))
    assert [r.range.start.line for r in creature] == [4, 28, 41, 51, 66]


@aio
async def test_rename_a_let_and_refuse_a_parts_name(client: LanguageClient) -> None:
    text = WALKER.replace("    fl = if angle(fl_hip)",
                          "    let behind = angle(fl_hip) < -90.0\n    fl = if angle(fl_hip)") \
        .replace("    fl_foot = angle(fl_hip) >= -90.0", "    fl_foot = not behind")
    uri = await open_doc(client, text)
    assert list(client.diagnostics[uri]) == []
    edit = await client.text_document_rename_async(T.RenameParams(
        text_document=doc_id(uri), position=at(text, "not behind", 5), new_name="rear"))
    assert edit is not None and edit.changes is not None
    edits = edit.changes[uri]
    assert [e.new_text for e in edits] == ["rear", "rear"]
    assert sorted(e.range.start.line for e in edits) == [
        text.count("\n", 0, text.index("let behind")),
        text.count("\n", 0, text.index("not behind"))]
    refused = await client.text_document_rename_async(T.RenameParams(
        text_document=doc_id(uri), position=at(text, "not behind", 5), new_name="fl_hip"))
    assert refused is None


# --- quick fixes (issue 19, item 6) --------------------------------------------------------

@aio
async def test_a_did_you_mean_is_offered_as_a_quick_fix(client: LanguageClient) -> None:
    assert SERVER[0].code_action_provider is not None
    text = WALKER.replace("fl = if angle(fl_hip) <", "fl = if angle(fl_hpi) <")
    uri = await open_doc(client, text)
    [diag] = [d for d in client.diagnostics[uri] if "did you mean 'fl_hip'" in d.message]
    where = at(text, "fl_hpi", 2)
    actions = await client.text_document_code_action_async(T.CodeActionParams(
        text_document=doc_id(uri), range=T.Range(start=where, end=where),
        context=T.CodeActionContext(diagnostics=[diag])))
    assert actions is not None and len(actions) == 1
    [fix] = actions
    assert isinstance(fix, T.CodeAction) and fix.kind == T.CodeActionKind.QuickFix
    assert fix.title == "Change 'fl_hpi' to 'fl_hip'" and list(fix.diagnostics) == [diag]
    [edit] = fix.edit.changes[uri]
    assert edit.new_text == "fl_hip" and edit.range.start == at(text, "fl_hpi")
    assert edit.range.end == at(text, "fl_hpi", 6)
    # Applied, the program checks: the fix was the one the message meant.
    lines = text.split("\n")
    row = lines[edit.range.start.line]
    lines[edit.range.start.line] = (row[:edit.range.start.character] + edit.new_text
                                    + row[edit.range.end.character:])
    assert [d.message for d in analyse("\n".join(lines)).diagnostics] == []
    # Nowhere near a did-you-mean: no action.
    elsewhere = at(text, "creature walker")
    none = await client.text_document_code_action_async(T.CodeActionParams(
        text_document=doc_id(uri), range=T.Range(start=elsewhere, end=elsewhere),
        context=T.CodeActionContext(diagnostics=[])))
    assert not none


# --- completion -----------------------------------------------------------------------------

@aio
async def test_completion_offers_the_parts_a_sensor_takes(client: LanguageClient) -> None:
    text = WALKER.replace("fl = if angle(fl_hip) <", "fl = if angle() <")
    uri = await open_doc(client, text)
    assert await labels(client, uri, at(text, "angle()", 6)) == [
        "fl_hip", "fr_hip", "bl_hip", "br_hip"]
    text = WALKER.replace("fl = if angle(fl_hip) <", "fl = if contact(")
    uri = await open_doc(client, text)  # does not parse: the last good walker is used
    assert client.diagnostics[uri]
    assert await labels(client, uri, at(text, "contact(", 8)) == [
        "back", "front_left", "front_right", "back_left", "back_right"]


@aio
async def test_completion_in_a_sequence_offers_the_creatures_commands(
        client: LanguageClient) -> None:
    crank = (CREATURES / "crank.gp").read_text(encoding="utf-8")
    text = crank.replace("spin.forward kick.contract", "spin.forward k kick.contract")
    uri = await open_doc(client, text)
    # in op-code order: angular springs before motors
    assert await labels(client, uri, at(text, "k kick", 1)) == [
        "kick.contract", "kick.relax", "kick.stretch", "spin.reverse", "spin.off",
        "spin.forward", "nop"]
    assert await labels(client, uri, at(text, "kick.contract", 5)) == [
        "kick.contract", "kick.relax", "kick.stretch"]


@aio
async def test_completion_offers_the_components_without_a_tree(client: LanguageClient) -> None:
    text = WALKER.replace("    fr = if angle(fl_hip) < -90.0 then -2.0 else 2.0\n", "") \
        .replace("    fl_foot = angle(fl_hip) >= -90.0\n", "    \n")
    uri = await open_doc(client, text)
    found = await labels(client, uri, at(text, "    \n", 4))
    # in op-code order (claws before angular springs); at the start of a line, as
    # deep as the assignments, not the infix operators that would continue the
    # tree before; and a let may start there too
    assert found == ["fl_foot", "fr", "let"]
    deeper = text.replace("    \n", "        \n")  # where the printer puts "and ..."
    uri = await open_doc(client, deeper)
    found = await labels(client, uri, at(deeper, "        \n", 8))
    assert found == ["fl_foot", "fr", "and", "let", "or", "xor"]


@aio
async def test_no_completion_in_a_number_or_a_comment(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    assert await labels(client, uri, at(WALKER, "-90.0", 2)) == []  # -9|0.0
    assert await labels(client, uri, at(WALKER, "-90.0", 5)) == []  # -90.0|
    assert await labels(client, uri, at(WALKER, "gripping.")) == []


@aio
async def test_completion_offers_keywords_where_they_may_come(client: LanguageClient) -> None:
    text = WALKER.replace("fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0", "fl = ")
    uri = await open_doc(client, text)
    found = await labels(client, uri, at(text, "fl = ", 5))
    assert {"if", "not", "true", "false", "angle", "contact", "elevation", "sin"} <= set(found)
    assert "then" not in found and "bone" not in found
    top = await labels(client, uri, T.Position(text.count("\n"), 0))
    assert top == ["controller", "creature", "sequence"]
    body = await labels(client, uri, at(text, "    joint fl_hip"))
    assert {"bone", "joint", "spring", "claw", "angular", "motor", "gravity"} <= set(body)


@aio
async def test_completion_in_a_creature_being_written(client: LanguageClient) -> None:
    text = WALKER + "\ncreature new {\n    bone a (0.0, 0.0) -> (1.0, 0.0)\n    " \
        "bone b (1.0, 0.0) -> (2.0, 0.0)\n    joint j a.end b.start\n    angular s "
    uri = await open_doc(client, text)
    end = T.Position(line=text.count("\n"), character=len(text.rsplit("\n", 1)[1]))
    assert await labels(client, uri, end) == ["j"]  # the joints declared so far
    found = await labels(client, uri, at(text, "a.end", 2))
    assert found == ["start", "mid", "end"]
    header = WALKER + "\ncontroller c for "
    uri = await open_doc(client, header)
    end = T.Position(line=header.count("\n"), character=len("controller c for "))
    assert await labels(client, uri, end) == ["walker"]


# --- symbols and robustness -----------------------------------------------------------------

@aio
async def test_document_symbols_are_a_tree(client: LanguageClient) -> None:
    uri = await open_doc(client, WALKER)
    found = await client.text_document_document_symbol_async(
        T.DocumentSymbolParams(text_document=doc_id(uri)))
    assert [(s.name, s.kind) for s in found] == [
        ("walker", T.SymbolKind.Struct), ("trot", T.SymbolKind.Function),
        ("march", T.SymbolKind.Array), ("pace", T.SymbolKind.Function),
        ("bound", T.SymbolKind.Function)]
    walker, trot, *_ = found
    assert [c.name for c in walker.children][:6] == [
        "back", "front_left", "front_right", "back_left", "back_right", "fl_hip"]
    assert len(walker.children) == 17
    assert walker.selection_range == rng((4, 9), (4, 15))
    assert [c.name for c in trot.children] == [
        "fl", "br", "fr", "bl", "fl_foot", "br_foot", "fr_foot", "bl_foot"]


@aio
async def test_a_request_about_an_unknown_document_is_answered(client: LanguageClient) -> None:
    found = await client.text_document_hover_async(
        T.HoverParams(text_document=doc_id("file:///nowhere/never-opened.gp"),
                      position=T.Position(line=0, character=0)))
    assert found is None
    uri = await open_doc(client, WALKER)  # and the server still works
    assert await hover_text(client, uri, at(WALKER, "fl_hip) <"))


@aio
async def test_the_log_file_has_the_servers_messages_not_the_traffic(
        client: LanguageClient, tmp_path: Path) -> None:
    from pygls.lsp.client import LanguageClient as Client

    log = tmp_path / "lsp.log"
    other = Client("log-test", "1")
    await other.start_io(GPDSL, "lsp", "--log-file", str(log))
    await other.initialize_async(T.InitializeParams(capabilities=CAPABILITIES))
    other.initialized(T.InitializedParams())
    uri = "file:///lsp-test/logged.gp"
    other.text_document_did_open(T.DidOpenTextDocumentParams(
        T.TextDocumentItem(uri=uri, language_id="gpdsl", version=1, text=WALKER)))
    found = await other.text_document_hover_async(
        T.HoverParams(text_document=doc_id(uri), position=at(WALKER, "fl_hip) <")))
    assert found is not None
    await other.text_document_completion_async(
        T.CompletionParams(text_document=doc_id(uri), position=at(WALKER, "angle(", 6)))
    await other.shutdown_async(None)
    other.exit(None)
    await other.stop()
    written = log.read_text(encoding="utf-8")
    assert "gpdsl lsp" in written and "starting on stdio" in written
    assert "Sending data" not in written and "front_left.start" not in written


def test_positions_are_converted_to_the_clients_encoding(monkeypatch) -> None:
    from gpdsl.lsp.server import GpdslServer
    from gpdsl.lsp.tokens import Lines

    server = GpdslServer()
    lines = Lines("bone\n# \u00e9\U0001f642x\n")  # "x" is code point 4 of line 1
    for encoding, units in (("utf-8", 8), ("utf-16", 5), ("utf-32", 4)):
        monkeypatch.setattr(server, "_encoding", lambda e=encoding: e)
        pos = server.to_client(lines, 1, 4)
        assert pos == T.Position(line=1, character=units)
        assert server.from_client(lines, pos) == (1, 4)


def test_without_pygls_the_command_says_what_to_install(monkeypatch, capsys) -> None:
    for name in [m for m in sys.modules if m.startswith("gpdsl.lsp.server")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pygls", None)
    monkeypatch.setitem(sys.modules, "pygls.lsp.server", None)
    assert main(["lsp"]) == 1
    err = capsys.readouterr().err
    assert err == ("gpdsl lsp needs the lsp extra: pip install 'gpdsl[lsp]' "
                   "(in a checkout: pip install -e '.[lsp]')\n")


# --- the pure layer on any text ---------------------------------------------------------------

_EXAMPLES = [p.read_text(encoding="utf-8") for p in sorted(CREATURES.glob("*.gp"))]
_PIECES = ["{", "}", "(", ")", ",", ".", "=", "->", "-", "#", "\n", " ", "creature ",
           "controller c for walker ", "sequence s for crank ", "bone", "angle(", "if ",
           "then", "nop", "1e999", "é", "\r", "\f", "\x00", "fl.", "((((", "🙂"]


@st.composite
def _mutated(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(_EXAMPLES))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = draw(st.integers(i, min(len(text), i + 40)))
        what = draw(st.sampled_from(["delete", "insert", "copy"]))
        if what == "delete":
            text = text[:i] + text[j:]
        elif what == "insert":
            text = text[:i] + draw(st.sampled_from(_PIECES)) + text[i:]
        else:
            text = text[:i] + text[i:j] + text[i:]
    return text


_TEXT = st.one_of(_mutated(), st.text(max_size=300),
                  st.lists(st.sampled_from(_PIECES), max_size=60).map("".join))


@settings(max_examples=examples(200))
@given(text=_TEXT, points=st.lists(st.tuples(st.integers(0, 60), st.integers(0, 120)),
                                   max_size=8))
def test_analysis_and_every_lookup_survive_any_text(text: str, points) -> None:
    a = analyse(text)
    n = len(a.lines)
    for d in a.diagnostics:
        s = d.span
        assert 0 <= s.line < n and (s.line, s.col) <= (s.end_line, s.end_col)
        assert d.message and d.severity in ("error", "warning")
    if a.clean:
        assert not any(d.source == "syntax" for d in a.diagnostics)
    symbols(a)
    for line, col in points:
        hover(a, line, col)
        complete(a, line, col)
        definition(a, line, col)
        references(a, line, col)


def test_comments_before_broken_declarations_are_no_empty_program() -> None:
    text = "# hi\n" + "".join(f"controller {n} for w {{ c = < }}\n" for n in "abd")
    found = analyse(text).diagnostics
    assert [d.span.line for d in found] == [1, 2, 3]
    assert not any(d.message.startswith("empty program") for d in found)


_DECLS = {
    "comment": "# a comment\n",
    "blank": "\n",
    "creature": "creature w {\n    bone b (0.0, 0.0) -> (1.0, 0.0)\n}\n",
    "controller": "controller c for w {\n}\n",
    "sequence": "sequence s for w {\n    nop\n}\n",
    "broken controller": "controller a for w { c = < }\n",
    "broken sequence": "sequence q for w { x. }\n",
    "broken creature": "creature k { bone }\n",
    "open controller": "controller o for w {\n    c = 1.0\n",
}


@settings(max_examples=examples(150))
@given(comment=st.booleans(), pieces=st.lists(st.sampled_from(sorted(_DECLS)), max_size=12))
def test_never_an_empty_program_error_when_there_is_a_declaration(
        comment: bool, pieces: list[str]) -> None:
    pieces = ["comment", *pieces] if comment else pieces
    text = "".join(_DECLS[p] for p in pieces)
    empty = [d for d in analyse(text).diagnostics if d.message.startswith("empty program")]
    has_decl = any(p not in ("comment", "blank") for p in pieces)
    assert bool(empty) == (not has_decl)
