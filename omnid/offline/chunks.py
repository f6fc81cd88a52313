"""A sweep split into chunks: each chunk one batch, run here or on a Dask worker, rows streamed.

What travels to a worker is a :class:`ChunkJob` (the base parameters, the chunk's varied values,
the command and the sampling: a few kB), and what comes back is the chunk's metric rows; traces
never leave the worker. Every robot of a batch runs the same bits as alone, so the rows do not
depend on how the grid is chunked or where a chunk runs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from omnid.errors import OperationError
from omnid.offline.metrics import METRIC_COLUMNS, BodyCommand
from omnid.offline.run import Sampling, run_metrics
from omnid.offline.variants import SweepPlan, chunk_params

#: variants per chunk when not given: a batch this large already fills every core
DEFAULT_CHUNK = 20_000


@dataclass(frozen=True, kw_only=True)
class VariantChunk:
    """Variants ``start..start+len(values)-1`` of a sweep: the base parameters, the varied
    keys and their values, the sampling and the numba threads to run on (0: leave them)."""

    base: Any
    keys: tuple[str, ...]
    integer: tuple[bool, ...]
    values: np.ndarray
    sampling: Sampling
    start: int
    threads: int = 0

    @property
    def stop(self) -> int:
        return self.start + int(self.values.shape[0])


@dataclass(frozen=True, kw_only=True)
class ChunkJob(VariantChunk):
    """One chunk of a sweep in empty space, self-contained: its rows are the metrics."""

    command: BodyCommand

    def run(self) -> ChunkResult:
        """Simulate the chunk as one batch and return its metric rows."""
        use_threads(self.threads)
        params = chunk_params(self.base, self.keys, self.integer, self.values)
        result = run_metrics(params, self.command, self.sampling, validated=True).result()
        metrics = np.column_stack([result[name] for name in METRIC_COLUMNS])
        return ChunkResult(self.start, self.values, metrics)


def use_threads(threads: int) -> None:
    """Numba's thread count for this chunk (0: leave it)."""
    if threads > 0:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]


class Job(Protocol):
    """A chunk of a sweep: its first variant, its varied values, and how to run it."""

    @property
    def start(self) -> int: ...

    @property
    def values(self) -> np.ndarray: ...

    @property
    def stop(self) -> int: ...

    def run(self) -> ChunkResult: ...


@dataclass(frozen=True)
class ChunkResult:
    """Metric rows (n, len(METRIC_COLUMNS)) of a chunk (a world chunk: its outcome rows)."""

    start: int
    values: np.ndarray
    metrics: np.ndarray


def run_chunk(job: Job) -> ChunkResult:
    """Run one chunk (here or on a worker) and return its rows."""
    return job.run()


def chunk_jobs(
    base: Any,
    plan: SweepPlan,
    command: BodyCommand,
    sampling: Sampling,
    chunk: int,
    threads: int = 0,
) -> Iterator[ChunkJob]:
    """The plan cut into jobs of at most ``chunk`` variants, in variant order (lazily)."""
    total = len(plan)
    for start in range(0, total, chunk):
        stop = min(start + chunk, total)
        yield ChunkJob(
            base=base,
            keys=plan.keys,
            integer=plan.integer,
            values=plan.values(start, stop),
            command=command,
            sampling=sampling,
            start=start,
            threads=threads,
        )


class ChunkFailed(OperationError, RuntimeError):
    """A chunk failed twice; carries the job (its variants) and the last error."""

    def __init__(self, job: Job, error: BaseException) -> None:
        super().__init__(f"variants {job.start}..{job.stop - 1}: {error!r}")
        self.job = job
        self.error = error


def run_local(
    jobs: Iterable[Job],
    on_result: Callable[[ChunkResult], None],
    on_failure: Callable[[ChunkFailed], None],
) -> None:
    """Run the chunks one after the other in this process (each one threaded batch)."""
    for job in jobs:
        try:
            result = _with_retry(job)
        except ChunkFailed as failed:
            on_failure(failed)
            continue
        on_result(result)


def _with_retry(job: Job) -> ChunkResult:
    try:
        return run_chunk(job)
    except Exception:  # noqa: BLE001 - a chunk's failure is retried once, then reported
        try:
            return run_chunk(job)
        except Exception as error:  # noqa: BLE001
            raise ChunkFailed(job, error) from error
