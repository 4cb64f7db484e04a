"""The genetic algorithm: engine, executors and the run directory.

* :mod:`gpdsl.evolution.engine`: :func:`~gpdsl.evolution.engine.evolve` and
  :func:`~gpdsl.evolution.engine.resume`;
* :mod:`gpdsl.evolution.options`: the options of a run and their defaults;
* :mod:`gpdsl.evolution.breed`: initial population, selection and variation;
* :mod:`gpdsl.evolution.executors`: in-process, process-pool and Dask evaluation;
* :mod:`gpdsl.evolution.rundir`: the run directory, and helpers to read one;
* :mod:`gpdsl.evolution.command`: ``gpdsl evolve``.

(The package is named for what it is, not for the verb, so that ``gpdsl.evolve``
stays the function whatever submodules have been imported. Importing it stays
cheap: numpy and pymunk load only when a run starts.)
"""
