"""Expression trees to callables: the reference interpreter, the compiler and the simplifier."""
