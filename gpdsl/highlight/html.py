"""Highlighted HTML for the pages' source panes, one source line at a time.

The pages (``gpdsl play``, ``gpdsl report``) lay a source out as one block per
line and add hooks of their own (the op-code playing, the components'
colours), so this module gives tokens and HTML *per line* rather than a whole
``<pre>``: :func:`line_tokens` splits the lexer's tokens at the newlines, and
:func:`highlight_lines` renders each line as HTML-escaped text in
``<span class="k">``-style spans. The class names are Pygments' standard short
names (:data:`pygments.token.STANDARD_TYPES`: ``k`` keyword, ``kd`` declaration,
``c1`` comment, ``nb`` builtin, ``mf`` float...), so a Pygments style sheet
works on them too; :func:`highlight_css` gives the pages' own colours, scoped
to the panes. Only the tags are added: the text content (what a copy gives) is
the source, unchanged.
"""

from __future__ import annotations

import html

from pygments.token import STANDARD_TYPES, Name, Text, _TokenType

from gpdsl.highlight.lexer import GpdslLexer

__all__ = ["line_tokens", "css_class", "token_html", "highlight_lines", "highlight_inline",
           "highlight_css", "HIGHLIGHT_CSS", "LIGHT", "DARK", "PLAIN"]

_LEXER = GpdslLexer()

#: Token types drawn in the text's own colour: no span for them.
PLAIN = frozenset({Text, Text.Whitespace, Name})

#: Colours per short class name, on a light background (the pages' #f7f5f0 code
#: pane and the #ffd166 of the op-code playing: every one has a contrast of at
#: least 4.5:1 on both, tests/test_highlight.py checks it) ...
LIGHT: dict[str, str] = {
    "c1": "#575d64", "kd": "#8e24aa", "k": "#8e24aa", "ow": "#8e24aa", "kc": "#9c3900",
    "mf": "#9c3900", "mi": "#9c3900", "nb": "#005f85", "nf": "#2450b0", "nc": "#7a4f00",
    "nv": "#a12c25", "na": "#1f6a25", "o": "#4b4f55", "p": "#55595e", "err": "#b00020",
}
#: ... and on a dark one (#1e1e1e, #0d1117), for a page or notebook drawn dark.
DARK: dict[str, str] = {
    "c1": "#8b949e", "kd": "#d2a8ff", "k": "#d2a8ff", "ow": "#d2a8ff", "kc": "#ffa657",
    "mf": "#ffa657", "mi": "#ffa657", "nb": "#56d4dd", "nf": "#79c0ff", "nc": "#e3b341",
    "nv": "#ff7b72", "na": "#7ee787", "o": "#c9d1d9", "p": "#a0a8b0", "err": "#ff6b6b",
}
_STYLE = {"c1": "font-style: italic; ", "kd": "font-weight: 600; ", "nc": "font-weight: 600; ",
          "err": "text-decoration: underline wavy; "}


def css_class(ttype: _TokenType) -> str:
    """Pygments' short class name of a token type (its nearest named parent's)."""
    while ttype not in STANDARD_TYPES:
        parent = ttype.parent
        assert parent is not None  # Token, the root of every type, is a standard one
        ttype = parent
    return STANDARD_TYPES[ttype]


def line_tokens(text: str) -> list[list[tuple[_TokenType, str]]]:
    """The tokens of ``text``, line by line: ``text.split("\\n")`` has as many
    lines, and each line's token texts join to that line."""
    lines: list[list[tuple[_TokenType, str]]] = [[]]
    for _, ttype, value in _LEXER.get_tokens_unprocessed(text):
        for i, part in enumerate(value.split("\n")):
            if i:
                lines.append([])
            if part:
                lines[-1].append((ttype, part))
    return lines


def token_html(ttype: _TokenType, value: str, inline: bool = False) -> str:
    """One token, HTML-escaped, in a span of its class (plain names and
    whitespace bare); ``inline``: with its colour in a ``style`` attribute
    instead, for a fragment shown where no stylesheet comes with it (a
    notebook's output)."""
    text = html.escape(value, quote=True)
    if ttype in PLAIN:
        return text
    cls = css_class(ttype)
    if not inline:
        return f'<span class="{cls}">{text}</span>'
    colour = LIGHT.get(cls)
    return f'<span style="{_STYLE.get(cls, "")}color: {colour};">{text}</span>' if colour else text


def highlight_lines(text: str, inline: bool = False) -> list[str]:
    """Each line of ``text`` (split at ``\\n``) as highlighted HTML, without the
    newline (``inline``: as :func:`token_html`)."""
    return ["".join(token_html(t, v, inline) for t, v in line) for line in line_tokens(text)]


def highlight_inline(text: str) -> str:
    """``text`` as highlighted HTML with the colours in ``style`` attributes."""
    return "\n".join(highlight_lines(text, inline=True))


def highlight_css(scope: str = ".gp-src", dark: bool = False) -> str:
    """The colours as CSS rules for the spans inside ``scope``."""
    colours = DARK if dark else LIGHT
    return "".join(f"{scope} .{cls} {{ {_STYLE.get(cls, '')}color: {c}; }}\n"
                   for cls, c in colours.items())


#: The pages' rules: light colours, for the code panes (``pre.gp-src``).
HIGHLIGHT_CSS = "\n/* gpdsl syntax highlighting (gpdsl.highlight) */\n" + highlight_css()
