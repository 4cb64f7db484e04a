"""Expression trees to callables: the reference interpreter, the compiler and the simplifier.

``gpdsl.compile`` is both this package and the public function
``gpdsl.compile(controller, creature)``: once any submodule is imported, Python
binds the package to ``gpdsl.compile``, so the package itself is made callable
and forwards to :func:`gpdsl.compile.codegen.compile`.
"""

from __future__ import annotations

import sys
import types
from typing import Any


class _CallablePackage(types.ModuleType):
    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        from gpdsl.compile.codegen import compile as compile_controller

        return compile_controller(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
