"""What the compiler knows about every node before it writes a line of Python.

The generated code should be what a careful person writes by hand: whole
subtrees as one Python expression, and a protected operator's overflow test
only where overflow can happen, and then once per expression rather than once
per operator. Three facts make that exact (bitwise equal to the interpreter):

* **Bounds.** Every Num value inside an evaluation is finite (sensors are
  sanitised when read), and IEEE rounding is monotone, so ``|fl(a + b)| <=
  fl(A + B)`` whenever ``|a| <= A`` and ``|b| <= B`` (likewise for ``*`` and
  division by a constant). An operator whose bound is finite cannot overflow
  and needs no test: ``sin(x) * y``, ``x + 1.5``, ``sqrt(x) * sqrt(y)``.
* **Propagation.** ``+ - *``, negation, ``sqrt``, ``log``, the numerator of
  ``/`` and the branches of ``if`` turn an infinite or NaN operand into an
  infinite or NaN result, or into one that does not depend on it (``x / 0``
  is 1.0 for every ``x``): they never hide one. So an expression built from
  them can skip every inner test: if its final value is finite, it is exactly
  the protected value (an inner overflow would have shown, or did not
  matter). If it is not finite (rare), the *slow* text recomputes it with the
  protected functions of :mod:`gpdsl.semantics`. Raw sensor readings are
  handled the same way: a NaN reading is one more non-finite value that must
  reach a test, and the slow text reads it through ``semantics.num``. A child
  at any other position (the operand of ``sin``, a comparison, a divisor, ...)
  must be exact, so it gets its own test first.
* **Pure, atomic operands.** An operand a template uses twice (the divisor in
  ``a / b if b else 1.0``) must be a name or a literal; anything else is
  computed into a temporary first.

:func:`analyse` computes all of it in one iterative post-order pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from gpdsl import semantics as S
from gpdsl.compiler.interpret import SensorKey, sensor_key
from gpdsl.syntax import ast as A

__all__ = ["Info", "analyse", "guarded", "template", "usable", "wrap", "literal",
           "MAX_EXPR_DEPTH"]

#: Deepest nesting of one generated expression before a part of it goes into a
#: temporary (Python's parser refuses ~200 nested parentheses).
MAX_EXPR_DEPTH = 30

# Templates over operand texts {0} {1} {2}. ``log`` uses its operand once:
# ``_abs(x) or 1.0`` is 1.0 exactly when x is a zero, and log(1.0) is 0.0,
# the protected log(0). ``atomic`` lists operands used twice.
#: op -> (fast template, slow template, atomic operands)
_UNARY: dict[str, tuple[str, str, tuple[int, ...]]] = {
    "-": ("-{0}", "-{0}", ()),
    "sin": ("_sin({0})", "_sin({0})", ()),
    "cos": ("_cos({0})", "_cos({0})", ()),
    "sqrt": ("_sqrt(_abs({0}))", "_sqrt(_abs({0}))", ()),
    "log": ("_log(_abs({0}) or 1.0)", "_log(_abs({0}) or 1.0)", ()),
    "exp": (f"_exp({{0}}) if {{0}} < {S.EXP_SAFE!r} else _sexp({{0}})", "", (0,)),
    "not": ("not {0}", "not {0}", ()),
}
_BINARY: dict[str, tuple[str, str, tuple[int, ...]]] = {
    "+": ("{0} + {1}", "_add({0}, {1})", ()),
    "-": ("{0} - {1}", "_sub({0}, {1})", ()),
    "*": ("{0} * {1}", "_mul({0}, {1})", ()),
    "/": ("{0} / {1} if {1} else 1.0", "_div({0}, {1})", (1,)),
    "**": ("_pow({0}, {1})", "", ()),
    ">": ("{0} > {1}", "", ()),
    ">=": ("{0} >= {1}", "", ()),
    "<": ("{0} < {1}", "", ()),
    "<=": ("{0} <= {1}", "", ()),
    "and": ("{0} and {1}", "", ()),
    "or": ("{0} or {1}", "", ()),
    "xor": ("{0} != {1}", "", ()),
}
_IF = ("{1} if {0} else {2}", "{1} if {0} else {2}", ())


@dataclass(slots=True)
class Info:
    """What the emitter needs to know about one node."""

    inline: bool  # computable as one pure expression, ``fast``, with no temporaries
    atomic: bool  # a name or a literal
    fast: str  # the expression (inline nodes)
    slow: str  # the same value computed with every test (pending nodes)
    pending: bool  # ``fast`` may overflow inside: whoever stores it must test it
    overflow: bool  # this operator's raw result may overflow
    depth: int  # nesting of ``fast``
    bound: float  # an upper bound of |value| (Num nodes)
    need: int  # temporaries to compute the node into one (non-inline nodes)
    value: float | bool | None = None  # the value of a constant subtree
    boolean: bool = False  # a Bool node (If.type walks down a chain: this does not)


def template(node: A.Expr) -> tuple[str, str, tuple[int, ...]]:
    """``(fast, slow, atomic operands)`` of an operator node."""
    if isinstance(node, A.Unary):
        return _UNARY[node.op]
    if isinstance(node, A.Binary):
        return _BINARY[node.op]
    if isinstance(node, A.If):
        return _IF
    raise TypeError(f"not an expression node: {type(node).__name__}")


def literal(value: object) -> str:
    """Python text for a constant: only ``True``/``False`` or the repr of a float
    checked to be finite (so never ``inf``/``nan``, and never source text)."""
    if type(value) is bool:
        return "True" if value else "False"
    if type(value) is not float or not math.isfinite(value):
        raise ValueError(f"Num constants must be finite floats, found {value!r}")
    text = repr(value)
    return f"({text})" if text.startswith("-") else text


def wrap(info: Info, slow: bool = False) -> str:
    text = info.slow if slow else info.fast
    return text if info.atomic else f"({text})"


def _propagating(node: A.Expr) -> tuple[int, ...]:
    """Operand positions where a non-finite operand gives a non-finite result, or
    a result that does not depend on that operand at all."""
    if isinstance(node, A.Unary):
        return (0,) if node.op in ("-", "sqrt", "log") else ()
    if isinstance(node, A.If):
        return (1, 2)  # the untaken branch does not matter
    if isinstance(node, A.Binary):
        if node.op in ("+", "-", "*"):
            return (0, 1)
        if node.op == "/":
            return (0,)  # inf / b is infinite, or b is 0 and x / 0 is 1.0 for every x
    return ()


def _boolean(node: A.Expr, kids: list[Info]) -> bool:
    if isinstance(node, A.If):
        return kids[1].boolean
    return node.type is A.Type.BOOL


def _bound(node: A.Expr, kids: list[Info], boolean: bool) -> tuple[float, bool]:
    """``(bound on |value|, whether the raw result may overflow)``."""
    M = S.MAX
    if isinstance(node, A.Num):
        return abs(node.value), False
    if isinstance(node, A.Sensor):
        return M, False
    if boolean:
        return 0.0, False
    if isinstance(node, A.Unary):
        b = kids[0].bound
        match node.op:
            case "-":
                return b, False
            case "sin" | "cos":
                return 1.0, False
            case "sqrt":
                return math.sqrt(b), False
            case "log":
                return 745.0, False  # |log x| <= 744.44 for every positive float
            case _:  # exp; the margin covers a libm that is not exactly monotone
                return (math.exp(b) * (1.0 + 1e-9) if b < 700.0 else M), False
    if isinstance(node, A.If):
        return max(kids[1].bound, kids[2].bound), False
    assert isinstance(node, A.Binary)
    ba, bb = kids[0].bound, kids[1].bound
    if node.op in ("+", "-"):
        r = ba + bb
    elif node.op == "*":
        r = ba * bb
    elif node.op == "/" and isinstance(node.right, A.Num):
        divisor = abs(node.right.value)
        r = ba / divisor if divisor else 1.0
    else:  # ** (clamped inside semantics.pow), / by a variable
        return M, node.op == "/"
    return (r, False) if r <= M else (M, True)


def _need(node: A.Expr, stored: list[int]) -> int:
    """Temporaries for a statement node whose listed children go into temporaries
    first (Sethi-Ullman: the neediest first, each into the next temporary)."""
    if isinstance(node, A.If):  # the condition and each branch reuse t{k}
        return max([1, *stored])
    ranked = sorted(stored, reverse=True)
    return max([1] + [n + i for i, n in enumerate(ranked)])


def _constant(value: float | bool) -> Info:
    text = literal(value)
    bound = 0.0 if isinstance(value, bool) else abs(value)
    return Info(True, True, text, text, False, False, 0, bound, 0, value,
                isinstance(value, bool))


def _fold(node: A.Expr, kids: list[Info]) -> Info | None:
    """Constant subtrees become constants, computed by the interpreter's own
    functions; an ``if`` with a constant condition becomes its taken branch."""
    if isinstance(node, A.If):
        cond = kids[0].value
        return None if cond is None else (kids[1] if cond else kids[2])
    if any(k.value is None for k in kids):
        return None
    if isinstance(node, A.Unary):
        return _constant(S.UNARY[node.op](kids[0].value))
    assert isinstance(node, A.Binary)
    return _constant(S.BINARY[node.op](kids[0].value, kids[1].value))


def usable(kid: Info, position: int, atomic: tuple[int, ...]) -> bool:
    """Whether a child can be written inline into its parent's statement."""
    return kid.inline and not kid.pending and (kid.atomic or position not in atomic)


def guarded(trees: Sequence[A.Expr], sensors: dict[SensorKey, int]) -> set[int]:
    """The Num sensors (by index) to sanitise up front: those read somewhere a
    NaN or an infinity would not surely reach an overflow test (a root, the
    operand of ``sin``, a comparison, ...). The others are read raw: a
    non-finite reading shows up at the next test like an overflow, and the
    slow path reads it through :func:`gpdsl.semantics.num`."""
    found: set[int] = set()
    for tree in trees:
        if isinstance(tree, A.Sensor) and tree.type is A.Type.NUM:
            found.add(sensors[sensor_key(tree)])
        stack = [tree]
        while stack:
            node = stack.pop()
            spread = _propagating(node)
            for i, kid in enumerate(node.children):
                if isinstance(kid, A.Sensor):
                    if kid.type is A.Type.NUM and i not in spread:
                        found.add(sensors[sensor_key(kid)])
                else:
                    stack.append(kid)
    return found


def analyse(trees: Sequence[A.Expr], sensors: dict[SensorKey, int],
            guard: set[int], lets: Sequence[A.Let] = ()) -> dict[int, Info]:
    """An :class:`Info` for every node of ``trees`` and of the bodies of ``lets``,
    keyed by ``id(node)``; ``guard`` as :func:`guarded` gives it (for the let
    bodies too: each is computed exactly, like a root).

    The value of let ``j`` is held in the local ``l{j}`` (the name is made up
    here, never the let's own name), so a :class:`~gpdsl.syntax.ast.Ref` is an
    exact atomic operand bounded like its let's body; a let whose body folds to
    a constant is that constant wherever it is used."""
    info: dict[int, Info] = {}
    local: dict[str, Info] = {}
    for j, lt in enumerate(lets):
        _analyse_tree(lt.expr, sensors, guard, info, local)
        body = info[id(lt.expr)]
        local[lt.name] = body if body.value is not None else Info(
            True, True, f"l{j}", f"l{j}", False, False, 0, body.bound, 0, None, body.boolean)
    for tree in trees:
        _analyse_tree(tree, sensors, guard, info, local)
    return info


def _analyse_tree(tree: A.Expr, sensors: dict[SensorKey, int], guard: set[int],
                  info: dict[int, Info], local: dict[str, Info]) -> None:
    """Add the Info of every node of ``tree`` to ``info`` (post-order, explicit stack)."""
    stack: list[tuple[A.Expr, bool]] = [(tree, False)]
    while stack:
        node, ready = stack.pop()
        if id(node) in info:
            continue
        nodes = node.children
        if nodes and not ready:
            stack.append((node, True))
            stack.extend((k, False) for k in nodes)
            continue
        if isinstance(node, A.Ref):
            info[id(node)] = local[node.name]
            continue
        kids = [info[id(k)] for k in nodes]
        boolean = _boolean(node, kids)
        bound, overflow = _bound(node, kids, boolean)
        if isinstance(node, A.Sensor):
            n = sensors[sensor_key(node)]
            raw = node.type is A.Type.NUM and n not in guard
            info[id(node)] = Info(True, True, f"s{n}", f"_num(s{n})" if raw else f"s{n}",
                                  raw, False, 0, bound, 0, None, boolean)
            continue
        if not nodes:
            assert isinstance(node, (A.Num, A.Bool))  # the leaves not handled above
            if isinstance(node, A.Num) and type(node.value) is not float:
                raise ValueError(f"Num constants must be floats, found {node.value!r}")
            if isinstance(node, A.Bool) and type(node.value) is not bool:
                raise TypeError(f"Bool constants must be bools, found {node.value!r}")
            info[id(node)] = _constant(node.value)
            continue
        folded = _fold(node, kids)
        if folded is not None:
            info[id(node)] = folded
            continue
        fast, slow, atomic = template(node)
        spread = _propagating(node)
        depth = 1 + max(k.depth for k in kids)
        inline = depth <= MAX_EXPR_DEPTH and all(
            k.inline and (k.atomic or i not in atomic) and (not k.pending or i in spread)
            for i, k in enumerate(kids))
        if inline:
            pending = overflow or any(k.pending for k in kids)
            text = fast.format(*(wrap(k) for k in kids))
            if pending:
                slow_text = slow.format(*(wrap(k, slow=True) for k in kids))
            else:
                slow_text = text
            info[id(node)] = Info(True, False, text, slow_text, pending, overflow, depth,
                                  bound, 0, None, boolean)
        else:
            stored = [1 if k.inline else k.need for i, k in enumerate(kids)
                      if not usable(k, i, atomic)]
            info[id(node)] = Info(False, False, "", "", False, overflow, depth, bound,
                                  _need(node, stored), None, boolean)
