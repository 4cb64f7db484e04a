"""The reference interpreter: the oracle every other evaluator is tested against.

It states the semantics as plainly as possible: a walk over the typed AST that
calls the functions of :mod:`gpdsl.semantics` for every operator. It favours
clarity over speed, is never recursive (an explicit stack, so trees 10,000 deep
and more work) and short-circuits ``if``: only the taken branch is evaluated.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from gpdsl import semantics as S
from gpdsl.syntax import ast as A

__all__ = ["interpret", "let_values", "sensor_key", "SensorKey"]

#: A sensor reading is addressed by (sensor kind, part name), e.g. ("angle", "neck").
SensorKey = tuple[str, str]

_EVAL, _APPLY = 0, 1


def sensor_key(node: A.Sensor) -> SensorKey:
    """The key of a sensor node in a sensor state: ``(kind, part)``; a sensor of
    several parts (3D ``azimuth``, which 2D worlds reject) joins them with commas."""
    return (node.kind, node.args[0] if len(node.args) == 1 else ",".join(node.args))


def interpret(expr: A.Expr, state: Mapping[SensorKey, float | bool],
              env: Mapping[str, float | bool] | None = None) -> float | bool:
    """The value of ``expr`` when the sensors read ``state`` and the lets it
    refers to have the values of ``env`` (see :func:`let_values`).

    A finite float for a Num tree, a bool for a Bool tree; never raises on any
    reading (a missing sensor key or let is a KeyError: that is a caller's bug).
    """
    lets: Mapping[str, float | bool] = env or {}
    values: list[float | bool] = []
    todo: list[tuple[int, A.Expr]] = [(_EVAL, expr)]
    while todo:
        step, node = todo.pop()
        match node:
            case A.Num(value=v) | A.Bool(value=v):
                values.append(v)
            case A.Sensor():
                reading = state[sensor_key(node)]
                values.append(S.truth(reading) if node.type is A.Type.BOOL else S.num(reading))
            case A.Ref(name=name):
                values.append(lets[name])
            case A.Unary(op=op, operand=x):
                if step == _EVAL:
                    todo += [(_APPLY, node), (_EVAL, x)]
                else:
                    values.append(S.UNARY[op](values.pop()))
            case A.Binary(op=op, left=a, right=b):
                if step == _EVAL:
                    todo += [(_APPLY, node), (_EVAL, b), (_EVAL, a)]
                else:
                    right = values.pop()
                    values.append(S.BINARY[op](values.pop(), right))
            case A.If(cond=c, then=t, orelse=e):
                if step == _EVAL:
                    todo += [(_APPLY, node), (_EVAL, c)]
                else:
                    # The branch's value, once computed, is the value of the if.
                    todo.append((_EVAL, t if values.pop() else e))
            case _:
                raise TypeError(f"not an expression node: {type(node).__name__}")
    (result,) = values
    return result


def let_values(lets: Iterable[A.Let], state: Mapping[SensorKey, float | bool]
               ) -> dict[str, float | bool]:
    """The value of every let, in order (each sees the values of those above it),
    once: the environment the trees of one control tick are evaluated in."""
    env: dict[str, float | bool] = {}
    for lt in lets:
        env[lt.name] = interpret(lt.expr, state, env)
    return env
