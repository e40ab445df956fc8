"""Studies on an existing Dask distributed cluster (optional extra ``nnverify[dask]``).

The local process pool (:mod:`nnverify.study.pool`) is the embedded default and needs nothing
started. To use many machines, start a scheduler and workers (``dask scheduler``,
``dask worker tcp://HOST:8786``, every worker with nnverify installed) and pass the scheduler's
address: :func:`scheduler_executor` connects a :class:`distributed.Client` and yields its
:class:`concurrent.futures.Executor` (``client.get_executor()``), which every study function
takes as ``executor=``. Each sample carries its own seed, ``SeedSequence(seed, spawn_key=(problem,
k))``, so results are identical on Dask and on the local pool.

Dask is imported only here, inside the function, and only when a scheduler is named.
"""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Iterator
from contextlib import contextmanager

from nnverify.errors import InvalidInput

__all__ = ["DEFAULT_CONNECT_TIMEOUT", "scheduler_executor"]

#: Seconds to wait for the scheduler to answer when connecting (the connection only: no
#: decision and no sample depends on time).
DEFAULT_CONNECT_TIMEOUT = 10


@contextmanager
def scheduler_executor(address: str, *, connect_timeout: int = DEFAULT_CONNECT_TIMEOUT) -> Iterator[cf.Executor]:
    """A concurrent.futures executor on the Dask scheduler at ``address`` (closed on exit).

    Parameters
    ----------
    address : str
        A running Dask distributed scheduler, e.g. ``tcp://127.0.0.1:8786``.
    connect_timeout : int
        Seconds to wait for the connection (a count; only the connection is timed).

    Raises
    ------
    InvalidInput
        Dask is not installed, ``connect_timeout`` is not a positive integer, or the scheduler
        cannot be reached (the message names the address).
    """
    if isinstance(connect_timeout, bool) or not isinstance(connect_timeout, int) or connect_timeout < 1:
        raise InvalidInput(f"connect timeout must be a positive integer count of seconds, got {connect_timeout!r}")
    if not isinstance(address, str) or not address.strip():
        raise InvalidInput(f"--scheduler: expected an address such as tcp://127.0.0.1:8786, got {address!r}")
    try:
        from distributed import Client
    except ImportError as exc:
        raise InvalidInput("--scheduler needs Dask: pip install 'nnverify[dask]' "
                           f"(import failed: {exc})") from None
    try:
        client = Client(address, timeout=connect_timeout, set_as_default=False)
    except (OSError, ValueError, TypeError, RuntimeError) as exc:
        raise InvalidInput(f"--scheduler {address}: cannot reach a Dask scheduler within {connect_timeout} s "
                           f"({type(exc).__name__}: {exc}); start one with 'dask scheduler' and "
                           "'dask worker ADDRESS'") from None
    try:
        yield client.get_executor()
    finally:
        client.close()
