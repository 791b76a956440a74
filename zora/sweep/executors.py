"""Executors: where the runs of a sweep go. One interface, two implementations.

``map_unordered(fn, items)`` yields ``fn(item)`` results as they finish. The local pool
uses worker processes on this machine; the dask executor sends the same calls to an
existing dask.distributed cluster. The sweep never knows which one it has.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import socket
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from zora.core.errors import SetupError


class Executor(Protocol):
    workers: int

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        """Results of ``fn`` over ``items``, in the order they finish."""

    def close(self) -> None:
        """Stop the workers (finished results are already yielded)."""


def _share_cores(threads: int) -> None:
    """Worker start-up: the numba kernels of each worker use its share of the cores, so
    workers do not oversubscribe the machine (two workers of two threads on two cores run
    slower than one); no more than numba may use (``NUMBA_NUM_THREADS`` in the user's
    environment can set that lower)."""
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


class LocalPool:
    """Worker processes on this machine (``workers`` defaults to the number of cores)."""

    def __init__(self, workers: int | None = None) -> None:
        cores = os.cpu_count() or 1
        self.workers = workers or cores
        context = multiprocessing.get_context("spawn")
        self._pool = cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                            initializer=_share_cores,
                                            initargs=(max(1, cores // self.workers),))

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        futures = [self._pool.submit(fn, item) for item in items]
        try:
            for future in cf.as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor:
    """An existing dask.distributed cluster at ``address`` (e.g. ``tcp://10.0.0.5:8786``)."""

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise SetupError("--scheduler needs dask: pip install 'zora-toolbox[cluster]'") \
                from None
        try:
            _probe(address)
            self._client = Client(address, timeout="10s")
        except OSError as exc:
            raise SetupError(f"cannot reach the dask scheduler at {address}: {exc}") from None
        self.workers = max(1, sum(self._client.nthreads().values()))

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        from distributed import as_completed

        futures = [self._client.submit(fn, item, pure=False) for item in items]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        self._client.close()


def _probe(address: str, timeout: float = 10.0) -> None:
    """Open and close a TCP connection to a ``tcp://host:port`` scheduler, so a refused
    connection is reported at once (distributed retries it until its timeout)."""
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp" or parts.hostname is None or parts.port is None:
        return  # other transports (tls, inproc, ucx) are left to distributed
    socket.create_connection((parts.hostname, parts.port), timeout=timeout).close()


def executor_for(workers: int | None = None, scheduler: str | None = None) -> Executor:
    return DaskExecutor(scheduler) if scheduler else LocalPool(workers)
