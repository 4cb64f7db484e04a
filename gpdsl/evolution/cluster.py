"""Connecting to a Dask cluster (``--executor dask://HOST:PORT``).

Only the connection lives here: a refused address fails at once with one line
instead of Dask's retries, and Dask's own loggers, which print tracebacks when
the scheduler goes away, are quiet while the client is connected (the
evaluator says what happened in one line). Evaluation on the cluster goes
through the client's :class:`concurrent.futures.Executor`, like the pool's.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import socket
from collections.abc import Callable

from gpdsl.evolution.rundir import RunError

__all__ = ["connect_dask"]


#: Dask's loggers that print tracebacks of their own when the scheduler goes
#: away; the evaluator says it in one line instead (see EvaluationError).
_DASK_LOGGERS = ("distributed.client", "distributed.core", "distributed.comm",
                 "distributed.batched", "distributed.utils")


def connect_dask(address: str) -> tuple[cf.Executor, int, str, Callable[[], None]]:
    """Connect to the Dask scheduler at ``address`` (``dask://HOST:PORT``): its
    executor, its worker threads, a description and a function that closes the
    client. A :class:`RunError` when it cannot."""
    try:
        from dask.distributed import Client
    except ImportError:  # pragma: no cover - dask is in the test extra
        raise RunError("the Dask executor needs dask[distributed] (pip install "
                       "'dask[distributed]')", address, 0, 0) from None
    tcp = "tcp://" + address.split("://", 1)[1]
    host, _, port = address.split("://", 1)[1].rpartition(":")
    try:
        # A refused connection fails here at once; Dask would retry until timeout.
        socket.create_connection((host.strip("[]"), int(port)), timeout=10).close()
    except OSError as err:
        raise RunError(f"cannot connect to the Dask scheduler at {tcp}: "
                       f"{err.strerror or err}", address, 0, 0) from None
    try:
        client = Client(tcp, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise RunError(f"cannot connect to the Dask scheduler at {tcp}: {err}",
                       address, 0, 0) from None
    loggers = [logging.getLogger(name) for name in _DASK_LOGGERS]
    levels = [log.level for log in loggers]
    for log in loggers:
        log.setLevel(logging.CRITICAL)

    def close() -> None:
        try:
            if client.status == "running":
                client.close()
            else:  # the scheduler is gone: do not wait for it (20 s by default)
                client.close(timeout=2)
        except Exception:  # noqa: BLE001 - nothing left to close properly
            pass
        finally:
            for log, level in zip(loggers, levels):
                log.setLevel(level)

    threads = sum(client.nthreads().values())
    return (client.get_executor(pure=False), max(1, threads),
            f"dask {tcp} ({threads} threads)", close)
