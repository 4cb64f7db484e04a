"""``gpdsl lsp``: a language server for editors, over stdio.

It reuses gpdsl's own parser, checker, lint and printer, so an editor shows
exactly what ``gpdsl check`` says and formats exactly as ``gpdsl fmt`` writes.
The modules split the work the way a request flows:

* :mod:`~gpdsl.lsp.tokens`: lark's lexer made total (it never stops at a bad
  character), spans and the line table positions are converted with;
* :mod:`~gpdsl.lsp.analysis`: text -> diagnostics and an index, once per
  document version, with recovery when a declaration does not parse;
* :mod:`~gpdsl.lsp.index`: names -> definitions and references, sequence
  commands, statements, built from the AST's positions and the tokens;
* :mod:`~gpdsl.lsp.navigation`, :mod:`~gpdsl.lsp.hover`,
  :mod:`~gpdsl.lsp.completion`: the features, as lookups in an analysis
  (:mod:`~gpdsl.lsp.words` says what each reserved word, sensor and function is);
* :mod:`~gpdsl.lsp.server`: the pygls server and :mod:`~gpdsl.lsp.protocol`,
  the wire (lenient framing, an answer to every request), the only modules
  importing pygls and lsprotocol; :mod:`~gpdsl.lsp.command`: the ``gpdsl lsp``
  subcommand.

Everything but ``server``, ``protocol`` and ``command`` is pure (no pygls), so
it is tested and benchmarked in-process. Positions inside this package are
0-based lines and code-point columns, lines counted at ``\\n`` as gpdsl counts
them; the server converts them to the client's lines (which also end at a lone
``\\r``) and position encoding at the edge.
"""
