"""Source text <-> AST: the grammar's parser, the typed AST and the canonical printer."""

from gpdsl.syntax import ast
from gpdsl.syntax.parser import load, parse
from gpdsl.syntax.printer import format

__all__ = ["ast", "parse", "load", "format"]
