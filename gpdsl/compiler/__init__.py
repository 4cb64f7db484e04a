"""Expression trees to callables: the reference interpreter, the compiler and the simplifier.

* :mod:`gpdsl.compiler.interpret`: the reference interpreter, the oracle;
* :mod:`gpdsl.compiler.codegen`: :func:`~gpdsl.compiler.codegen.compile`, public as
  ``gpdsl.compile``;
* :mod:`gpdsl.compiler.analysis`: bound analysis that places overflow checks;
* :mod:`gpdsl.compiler.simplify`: :func:`~gpdsl.compiler.simplify.simplify`, public
  as ``gpdsl.simplify``.

(The package is named for what it is, not for the verb, so that ``gpdsl.compile``
stays the function whatever submodules have been imported.)
"""
