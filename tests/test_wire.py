"""The genotype wire format: exact round trips, deep trees, clear refusals."""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpdsl import strategies as G
from gpdsl.syntax import ast as A
from gpdsl.syntax import wire as W
from tests.conftest import examples


def _same(a: A.Controller | A.Sequence, b: A.Controller | A.Sequence) -> None:
    """Equal, and bit for bit: dump() writes floats with repr, so -0.0 != 0.0."""
    assert type(a) is type(b) and a == b
    assert (a.name, a.creature, repr(a.every)) == (b.name, b.creature, repr(b.every))
    if isinstance(a, A.Controller):
        assert isinstance(b, A.Controller)
        assert [(x.target, A.dump(x.expr)) for x in a.assigns] == \
            [(y.target, A.dump(y.expr)) for y in b.assigns]
        assert [(x.name, A.dump(x.expr)) for x in a.lets] == \
            [(y.name, A.dump(y.expr)) for y in b.lets]
    else:
        assert isinstance(b, A.Sequence)
        assert a.table == b.table and a.codes == b.codes


@settings(max_examples=examples(1000))
@given(st.data())
def test_controllers_round_trip_exactly(data: st.DataObject) -> None:
    creature = data.draw(G.creatures())
    controller = data.draw(G.controllers(creature))
    text = W.encode(controller)
    _same(W.decode(text), controller)
    assert W.encode(W.decode(text)) == text


@settings(max_examples=examples(1000))
@given(st.data())
def test_sequences_round_trip_exactly(data: st.DataObject) -> None:
    creature = data.draw(G.creatures())
    sequence = data.draw(G.sequences(creature))
    text = W.encode(sequence)
    _same(W.decode(text), sequence)


@settings(max_examples=examples(1000))
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_finite_float_round_trips_bitwise(x: float) -> None:
    tree = A.Binary("+", A.Num(x), A.Unary("-", A.Num(-x)))
    back = W.decode_tree(json.loads(json.dumps(W.encode_tree(tree))))
    assert A.dump(back) == A.dump(tree)


def test_negative_zero_survives() -> None:
    c = A.Controller("g", "c", (A.Assign("m", A.Num(-0.0)),), -0.0)
    back = W.decode(W.encode(c))
    assert isinstance(back, A.Controller)
    assert repr(back.assigns[0].expr.value) == "-0.0"  # type: ignore[attr-defined]
    assert repr(back.every) == "-0.0"


def test_a_10000_deep_tree_round_trips() -> None:
    tree: A.Expr = A.Sensor("angle", ("j",))
    for i in range(10_000):
        tree = A.If(A.Bool(i % 2 == 0), A.Unary("sin", tree), A.Num(float(i)))
    c = A.Controller("g", "c", (A.Assign("m", tree),))
    back = W.decode(W.encode(c))
    assert back == c
    assert A.depth(back.assigns[0].expr) == A.depth(tree)  # type: ignore[union-attr]


GOOD = W.encode(A.Controller("g", "c", (A.Assign("m", A.Num(1.0)),)))


def _with(**changes: Any) -> str:
    doc = json.loads(GOOD)
    doc.update(changes)
    return json.dumps(doc)


@pytest.mark.parametrize("text", [
    "", "[]", "not json", '{"wire": 2}',
    _with(kind="creature"), _with(name=3),
    _with(trees=[["m", [["Num", "1"]]]]), _with(trees=[["m", [["Num", True]]]]),
    _with(trees=[["m", [["Binary", "+"], ["Num", 1.0]]]]),  # a child short
    _with(trees=[["m", [["Num", 1.0], ["Num", 2.0]]]]),  # two trees
    _with(trees=[["m", [["Binary", "@"], ["Num", 1.0], ["Num", 1.0]]]]),
    _with(trees=[["m", [["Unary", "eval"], ["Num", 1.0]]]]),
    _with(trees=[["m", [["Sensor", "angle"]]]]), _with(trees=[["m", [["Sensor", "x", "j"]]]]),
    _with(trees=[["m", [["Lambda"]]]]), _with(trees=[["m", []]]),
    _with(trees=[["m", [["Ref", "x", "Float"]]]]), _with(trees=[["m", [["Ref", 3, "Num"]]]]),
    _with(trees=[["m", [["Ref", "x"]]]]), _with(lets={"x": 1}),
    _with(lets=[["x"]]), _with(lets=[[1, [["Num", 1.0]]]]),
    _with(every="0.1"),
    GOOD.replace("1.0", "NaN"), GOOD.replace("1.0", "Infinity"), GOOD.replace("1.0", "1e999"),
    json.dumps({"wire": 1, "kind": "sequence", "name": "s", "creature": "c", "every": None,
                "table": [["a", "claw", "grip", "0"]], "codes": [0]}),
    json.dumps({"wire": 1, "kind": "sequence", "name": "s", "creature": "c", "every": None,
                "table": [], "codes": [1.5]}),
])
def test_malformed_wire_text_is_a_clear_error(text: str) -> None:
    with pytest.raises(ValueError, match="bad genotype wire text"):
        W.decode(text)
