"""The genetic algorithm: engine, executors and the run directory.

* :mod:`gpdsl.evolve.engine`: :func:`~gpdsl.evolve.engine.evolve` and
  :func:`~gpdsl.evolve.engine.resume`;
* :mod:`gpdsl.evolve.options`: the options of a run and their defaults;
* :mod:`gpdsl.evolve.breed`: initial population, selection and variation;
* :mod:`gpdsl.evolve.executors`: in-process, process-pool and Dask evaluation;
* :mod:`gpdsl.evolve.rundir`: the run directory, and helpers to read one;
* :mod:`gpdsl.evolve.command`: ``gpdsl evolve``.

``gpdsl.evolve`` is both this package and the public function
``gpdsl.evolve(file, creature, genome, ...)``: once any submodule is imported
(the CLI imports :mod:`gpdsl.evolve.command`), Python binds the package to the
name ``gpdsl.evolve``, so the package itself is made callable and forwards to
:func:`gpdsl.evolve.engine.evolve`, as :mod:`gpdsl.compile` does. Importing it
stays cheap: numpy and pymunk load only when a run starts.
"""

from __future__ import annotations

import sys
import types
from typing import Any


class _CallablePackage(types.ModuleType):
    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        from gpdsl.evolve.engine import evolve

        return evolve(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
