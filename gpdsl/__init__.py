"""gpdsl: a typed genetic-programming DSL and compiler for physics-based creature animations.

The public API is small:

* :func:`parse`, :func:`load` — source text or a file to an AST;
* :func:`check` — the strict type checker;
* :func:`gpdsl.lint.warnings` — located warnings about actuators that provably
  cannot bend a joint (``gpdsl check`` prints them);
* :func:`format` — the canonical printer (``parse(format(a)) == a``);
* :func:`compile` — a checked controller to a fast Python callable;
* :func:`simplify` — semantics-preserving rewriting of expression trees;
* :func:`evaluate` — play a controller on its creature in pymunk and score it;
* :func:`evolve` — the genetic algorithm;
* :func:`play` and :class:`Run` — for notebooks: a controller's player and a
  run directory opened read-only, each displaying itself (:mod:`gpdsl.notebook`);
* :mod:`gpdsl.strategies` — Hypothesis strategies for well-typed programs.
"""

from __future__ import annotations

import importlib
from typing import Any

from gpdsl import lint
from gpdsl.errors import DslError, DslSyntaxError, DslTypeError, DslWarning
from gpdsl.syntax.parser import load, parse
from gpdsl.syntax.printer import format
from gpdsl.types import check

__version__ = "0.1.0"

__all__ = [
    "parse", "load", "check", "format", "compile", "simplify", "evaluate", "evolve",
    "play", "Player", "Run", "examples",
    "DslError", "DslSyntaxError", "DslTypeError", "DslWarning", "lint", "__version__",
]

# The later stages pull in numpy and pymunk; import them only when used, so
# `gpdsl check` and `gpdsl fmt` start fast.
_LAZY = {
    "compile": ("gpdsl.compiler.codegen", "compile"),
    "simplify": ("gpdsl.compiler.simplify", "simplify"),
    "evaluate": ("gpdsl.world.simulate", "evaluate"),
    "evolve": ("gpdsl.evolution.engine", "evolve"),
    "strategies": ("gpdsl.strategies", None),
    "examples": ("gpdsl.examples", None),
    "play": ("gpdsl.notebook.player", "play"),
    "Player": ("gpdsl.notebook.player", "Player"),
    "Run": ("gpdsl.notebook.run", "Run"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module_name, attr = _LAZY[name]
        module = importlib.import_module(module_name)
        value = module if attr is None else getattr(module, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'gpdsl' has no attribute {name!r}")
