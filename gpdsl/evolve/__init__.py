"""The genetic algorithm: engine, executors and the run directory."""
