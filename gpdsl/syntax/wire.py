"""A compact text form of genotypes for sending them to evaluation workers.

Why not gpdsl source, the form everything else uses? A worker would have to
parse it with lark, and profiling ``gpdsl evolve --workers 2`` showed that parse
to be about 2.5 ms of a 14 ms evaluation: the pool process ran ~18% slower than
the parent (which evaluates its own share from the ASTs it holds) and the
parallel speed-up stalled near 1.7x. This form needs no grammar: it is one JSON
document, and ``json.loads`` plus a linear pass rebuilds the AST in a small
fraction of that time.

Why JSON text and not pickled ASTs: trees can be 10,000 levels deep (pickle
recurses over nested objects and fails on them), the wire must never be able
to run code, and Dask or any other executor ships a ``str`` as it is. Floats go
through ``repr`` (what :mod:`json` writes), which round-trips every finite
double exactly, ``-0.0`` included.

Layout: a tree is a *flat* pre-order list of nodes, each a short list whose
first item names the node kind; the arity follows from the kind, so no nesting
is needed and the JSON stays two levels deep however deep the tree is::

    ["Binary", "+"]  ["Unary", "sin"]  ["If"]
    ["Num", 2.0]  ["Bool", true]  ["Sensor", "angle", "fl_hip"]  ["Ref", "back", "Bool"]

A controller is ``{"wire": 1, "kind": "controller", "name", "creature",
"every", "trees": [[target, nodes], ...]}``, with ``"lets": [[name, nodes],
...]`` in order when it has any (so a controller without lets is sent exactly
as before lets existed); a sequence is ``{"wire": 1,
"kind": "sequence", "name", "creature", "every", "table": [[component, kind,
state, index], ...], "codes": [...]}``. Encoding and decoding both use
explicit stacks (no recursion over trees). Positions and comments are not
sent: they never take part in equality or evaluation.

This is a transport format only; run directories keep gpdsl source.
"""

from __future__ import annotations

import json
import math
from typing import Any

from gpdsl.syntax import ast as A

__all__ = ["encode", "decode", "encode_tree", "decode_tree", "WIRE_VERSION"]

WIRE_VERSION = 1

_UNARY_OPS = frozenset(A.UNARY_NUM_OPS + A.UNARY_BOOL_OPS)
_BINARY_OPS = frozenset(A.ARITH_OPS + A.COMPARE_OPS + A.LOGIC_OPS)
_TYPES = {t.value: t for t in A.Type}


def _node(node: A.Expr) -> list[Any]:
    match node:
        case A.Num(value=v):
            return ["Num", float(v)]
        case A.Bool(value=v):
            return ["Bool", bool(v)]
        case A.Sensor(kind=k, args=args):
            return ["Sensor", k, *args]
        case A.Unary(op=op):
            return ["Unary", op]
        case A.Binary(op=op):
            return ["Binary", op]
        case A.If():
            return ["If"]
        case A.Ref(name=name, type=t):
            return ["Ref", name, t.value]
    raise TypeError(f"not an expression node: {type(node).__name__}")


def encode_tree(tree: A.Expr) -> list[list[Any]]:
    """``tree`` as a flat pre-order list of nodes (see the module notes)."""
    out: list[list[Any]] = []
    stack = [tree]
    while stack:
        node = stack.pop()
        out.append(_node(node))
        kids = node.children
        for i in range(len(kids) - 1, -1, -1):
            stack.append(kids[i])
    return out


def encode(genotype: A.Controller | A.Sequence) -> str:
    """The wire text of a controller or sequence (compact JSON)."""
    doc: dict[str, Any]
    if isinstance(genotype, A.Controller):
        doc = {"wire": WIRE_VERSION, "kind": "controller", "name": genotype.name,
               "creature": genotype.creature, "every": genotype.every,
               "trees": [[a.target, encode_tree(a.expr)] for a in genotype.assigns]}
        if genotype.lets:
            doc["lets"] = [[lt.name, encode_tree(lt.expr)] for lt in genotype.lets]
    elif isinstance(genotype, A.Sequence):
        doc = {"wire": WIRE_VERSION, "kind": "sequence", "name": genotype.name,
               "creature": genotype.creature, "every": genotype.every,
               "table": [[c.component, c.kind, c.state, c.index]
                         for c in genotype.table.commands],
               "codes": list(genotype.codes)}
    else:
        raise TypeError(f"not a controller or sequence: {type(genotype).__name__}")
    return json.dumps(doc, allow_nan=False, separators=(",", ":"))


def _bad(what: str) -> ValueError:
    return ValueError(f"bad genotype wire text: {what}")


def _number(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _bad(f"{what} must be a finite number, found {v!r}")
    return float(v)


def _leaf_or_op(item: Any, stack: list[A.Expr]) -> A.Expr:
    """The node for one wire item, its children taken from ``stack`` (first child
    on top: the list is read back to front)."""
    if not isinstance(item, list) or not item or not isinstance(item[0], str):
        raise _bad(f"a node must be a list starting with its kind, found {item!r}")
    kind, n = item[0], len(item)
    if kind == "Num" and n == 2:
        return A.Num(_number(item[1], "a Num"))
    if kind == "Bool" and n == 2 and isinstance(item[1], bool):
        return A.Bool(item[1])
    if kind == "Sensor" and n >= 2 and item[1] in A.SENSOR_ARGS \
            and n - 2 == len(A.SENSOR_ARGS[item[1]]) \
            and all(isinstance(a, str) for a in item[2:]):
        return A.Sensor(item[1], tuple(item[2:]))
    if kind == "Ref" and n == 3 and isinstance(item[1], str) and item[2] in _TYPES:
        return A.Ref(item[1], _TYPES[item[2]])
    arity = {"Unary": 1, "Binary": 2, "If": 3}.get(kind)
    if arity is None or n != (1 if kind == "If" else 2):
        raise _bad(f"unknown node {item!r}")
    if len(stack) < arity:
        raise _bad(f"{kind} node is missing children")
    kids = [stack.pop() for _ in range(arity)]
    if kind == "Unary":
        if item[1] not in _UNARY_OPS:
            raise _bad(f"unknown unary operator {item[1]!r}")
        return A.Unary(item[1], kids[0])
    if kind == "Binary":
        if item[1] not in _BINARY_OPS:
            raise _bad(f"unknown binary operator {item[1]!r}")
        return A.Binary(item[1], kids[0], kids[1])
    return A.If(kids[0], kids[1], kids[2])


def decode_tree(items: Any) -> A.Expr:
    """The tree of a flat pre-order node list (the inverse of :func:`encode_tree`)."""
    if not isinstance(items, list) or not items:
        raise _bad("a tree must be a non-empty list of nodes")
    stack: list[A.Expr] = []
    for item in reversed(items):
        stack.append(_leaf_or_op(item, stack))
    if len(stack) != 1:
        raise _bad(f"{len(stack)} trees where one was expected")
    return stack[0]


def _refuse_constant(name: str) -> Any:
    raise _bad(f"{name} is not a number gpdsl allows")


def _every(doc: dict[str, Any]) -> float | None:
    every = doc.get("every")
    return None if every is None else _number(every, "every")


def _entry(entry: Any, what: str) -> tuple[str, A.Expr]:
    if not (isinstance(entry, list) and len(entry) == 2 and isinstance(entry[0], str)):
        raise _bad(f"a tree entry must be [{what}, nodes], found {entry!r}"[:200])
    return entry[0], decode_tree(entry[1])


def decode(text: str) -> A.Controller | A.Sequence:
    """The controller or sequence of a wire text. Raises ValueError for anything
    that :func:`encode` could not have written (it never evaluates anything)."""
    try:
        doc = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as err:
        raise _bad(str(err)) from None
    if not isinstance(doc, dict) or doc.get("wire") != WIRE_VERSION:
        raise _bad(f"not a version-{WIRE_VERSION} genotype document")
    name, creature = doc.get("name"), doc.get("creature")
    if not isinstance(name, str) or not isinstance(creature, str):
        raise _bad("name and creature must be strings")
    kind = doc.get("kind")
    if kind == "controller":
        trees = doc.get("trees")
        if not isinstance(trees, list):
            raise _bad("trees must be a list")
        lets = doc.get("lets", [])
        if not isinstance(lets, list):
            raise _bad("lets must be a list")
        assigns = tuple(A.Assign(*_entry(e, "target")) for e in trees)
        return A.Controller(name, creature, assigns, _every(doc),
                            tuple(A.Let(*_entry(e, "name")) for e in lets))
    if kind == "sequence":
        table, codes = doc.get("table"), doc.get("codes")
        if not isinstance(table, list) or not isinstance(codes, list):
            raise _bad("table and codes must be lists")
        commands = []
        for c in table:
            if not (isinstance(c, list) and len(c) == 4 and all(isinstance(x, str) for x in c[:3])
                    and isinstance(c[3], int) and not isinstance(c[3], bool)):
                raise _bad(f"a command must be [component, kind, state, index], found {c!r}")
            commands.append(A.Command(c[0], c[1], c[2], c[3]))
        if not all(isinstance(x, int) and not isinstance(x, bool) for x in codes):
            raise _bad("op-codes must be integers")
        return A.Sequence(name, creature, A.OpTable(tuple(commands)), tuple(codes), _every(doc))
    raise _bad(f"unknown kind {kind!r}")
