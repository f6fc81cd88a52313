"""Sweep chunks on a Dask distributed cluster (``omnid sweep --dask ADDRESS | local[:WORKERS]``).

Optional: needs ``pip install 'omnid[dask]'``. At most a few chunks per worker are in flight, so
a grid of any size streams through in bounded memory; results come back as they finish.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from omnid.errors import OperationError, UsageError
from omnid.offline.chunks import ChunkFailed, ChunkResult, Job, run_chunk


class LocalClusterError(OperationError, RuntimeError):
    """``--dask local``: the local cluster (scheduler or workers) could not start."""


DASK_HINT = "the Dask extra is not installed: pip install 'omnid[dask]'"
#: chunks in flight per worker thread (one running, one queued, one travelling)
IN_FLIGHT_PER_THREAD = 3


def parse_target(text: str) -> tuple[str | None, int]:
    """``local`` / ``local:W`` -> (None, W workers; 0 = one per core); else (address, 0)."""
    if text == "local" or text.startswith("local:"):
        count = text.partition(":")[2] or "0"
        if not count.isdigit():
            raise UsageError(f"--dask {text!r}: expected local or local:WORKERS")
        return None, int(count)
    if not text.strip():
        raise UsageError("--dask: give a scheduler address (tcp://host:8786) or local[:WORKERS]")
    return text, 0


@contextlib.contextmanager
def dask_client(target: str, processes: bool = True) -> Iterator[Any]:
    """A connected ``distributed.Client``; a local cluster is started and closed with it."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise UsageError(f"--dask: {DASK_HINT}") from None
    address, workers = parse_target(target)
    # the cluster's INFO chatter (nanny, scheduler start and stop) is not the sweep's output
    logging.getLogger("distributed").setLevel(logging.WARNING)
    if address is not None:
        with Client(address) as client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    try:
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=processes,
            dashboard_address=None,
            scheduler_port=0,
            # the scheduler serves HTTP (health, metrics) even without a dashboard, on 8787
            # unless told otherwise: a free port, so a cluster already running is no obstacle
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
        )
    except Exception as error:  # noqa: BLE001 - distributed wraps any start failure
        raise LocalClusterError(
            f"--dask {target}: the local cluster did not start: {error}"
        ) from None
    with cluster, Client(cluster) as client:
        yield client


def worker_threads(client: Any) -> int:
    """Total worker threads of the cluster (at least 1)."""
    info = client.scheduler_info()
    return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))


def run_dask(
    client: Any,
    jobs: Iterable[Job],
    on_result: Callable[[ChunkResult], None],
    on_failure: Callable[[ChunkFailed], None],
) -> None:
    """Run the chunks on the cluster; a failed chunk is retried once, then ``on_failure``.

    Ctrl+C (KeyboardInterrupt) cancels every chunk in flight before it propagates.
    """
    from distributed import as_completed

    limit = IN_FLIGHT_PER_THREAD * worker_threads(client)
    tries: dict[Any, tuple[Job, int]] = {}
    pending = as_completed()

    def submit(job: Job, attempt: int) -> None:
        future = client.submit(run_chunk, job, pure=False, key=f"omnid-chunk-{job.start}-{attempt}")
        tries[future] = (job, attempt)
        pending.add(future)

    try:
        for job in jobs:
            submit(job, 0)
            if len(tries) >= limit:
                _collect(next(pending), tries, submit, on_result, on_failure)
        for future in pending:
            _collect(future, tries, submit, on_result, on_failure)
    except BaseException:
        client.cancel(list(tries))
        raise


def _collect(
    future: Any,
    tries: dict[Any, tuple[Job, int]],
    submit: Callable[[Job, int], None],
    on_result: Callable[[ChunkResult], None],
    on_failure: Callable[[ChunkFailed], None],
) -> None:
    job, attempt = tries.pop(future)
    if future.status == "finished":
        on_result(future.result())
    elif attempt == 0:
        submit(job, 1)
    else:
        on_failure(ChunkFailed(job, future.exception()))
    future.release()
