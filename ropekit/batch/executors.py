"""Where a batch's jobs run: a local process pool (the default) or a Dask cluster.

Both run the same function, ropekit.batch.job.run_job, and yield (job id, Outcome) as jobs
finish, in whatever order they finish. A job whose worker dies (killed, out of memory) yields a
failed Outcome; it never stops the others. Each job runs on one thread: the local pool's workers
start with numba, BLAS and OpenMP limited to one thread, and run_job caps numba's threads itself
on a cluster's workers, which were started by someone else; so N single-threaded workers use N
cores.

dask.distributed is imported here only, and only when a Dask executor is asked for.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Iterator, Sequence

from ..errors import DependencyError, RopekitError
from .job import FAILED, Outcome, run_job

Call = tuple[str, dict, str]
"""The arguments of one run_job call: job id, scene document, source (for error messages)."""

SINGLE_THREAD = {name: "1" for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                        "MKL_NUM_THREADS")}
"""The environment of every worker process: one job per core, no oversubscription."""


class ExecutorError(RopekitError, RuntimeError):
    """A cluster that cannot be reached or started."""


def _died(job_id: str, reason: str) -> Outcome:
    return Outcome(job_id, FAILED, f"the worker running this job died: {reason}", 0.0, None)


@contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """os.environ with `values` set where the user has not set them (spawned children inherit it)."""
    added = {k: v for k, v in values.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)


class LocalPool:
    """`workers` processes on this machine (default: all cores), started fresh ("spawn"): a
    forked child would inherit the parent's numba and BLAS threads in whatever state they are."""

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise ValueError(f"workers must be a whole number of at least 1, got {workers!r}")
        self.workers = workers or os.cpu_count() or 1

    def describe(self) -> str:
        return f"a local pool of {self.workers} worker{'s' if self.workers != 1 else ''}"

    def run(self, calls: Sequence[Call]) -> Iterator[tuple[str, Outcome]]:
        if not calls:
            return
        context = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(min(self.workers, len(calls)), mp_context=context)
        try:
            with _environment(SINGLE_THREAD):  # workers are spawned as jobs are submitted
                futures = {pool.submit(run_job, *call): call[0] for call in calls}
            todo = set(futures)
            while todo:
                done, todo = wait(todo, return_when=FIRST_COMPLETED)
                for future in sorted(done, key=futures.get):
                    try:
                        yield futures[future], future.result()
                    except BrokenProcessPool as exc:
                        # the pool cannot tell which job killed its worker: every unfinished job fails
                        yield futures[future], _died(futures[future], str(exc) or "the process pool broke")
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class DaskCluster:
    """A Dask cluster: the running one at `scheduler` ("tcp://host:port"), or a LocalCluster of
    `local_workers` processes started for the batch and stopped after it. The workers need
    ropekit installed; they send each job's files back, so they need not share a file system."""

    def __init__(self, scheduler: str | None = None, local_workers: int | None = None,
                 connect_timeout: float = 10.0) -> None:
        if (scheduler is None) == (local_workers is None):
            raise ValueError("give a scheduler address or a number of local workers, not both or neither")
        if local_workers is not None and (isinstance(local_workers, bool) or not isinstance(local_workers, int)
                                          or local_workers < 1):
            raise ValueError(f"local_workers must be a whole number of at least 1, got {local_workers!r}")
        self.scheduler = scheduler
        self.local_workers = local_workers
        self.connect_timeout = connect_timeout  # [s] to reach a running cluster's scheduler

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"the Dask cluster at {self.scheduler}"
        return f"a Dask LocalCluster of {self.local_workers} worker{'s' if self.local_workers != 1 else ''}"

    def run(self, calls: Sequence[Call]) -> Iterator[tuple[str, Outcome]]:
        if not calls:
            return
        distributed = _dask()
        with self._client(distributed) as client:
            futures = {client.submit(run_job, *call, key=f"ropekit-{call[0]}-{os.urandom(6).hex()}", pure=False,
                                     retries=0): call[0] for call in calls}
            try:
                for future in distributed.as_completed(futures):
                    job_id = futures[future]
                    try:
                        yield job_id, future.result()
                    except Exception as exc:  # KilledWorker, a lost connection: this job's failure only
                        yield job_id, _died(job_id, f"{type(exc).__name__}: {exc}")
            finally:
                client.cancel(list(futures))

    @contextmanager
    def _client(self, distributed):
        if self.scheduler is not None:
            try:
                client = distributed.Client(self.scheduler, timeout=f"{self.connect_timeout}s")
            except (OSError, TimeoutError) as exc:
                raise ExecutorError(f"cannot connect to the Dask scheduler at {self.scheduler}: {exc}") from None
            with client:
                yield client
            return
        # the workers' statistical profiler samples every 10 ms: a quarter more time per job here
        with _environment({**SINGLE_THREAD, "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}):
            cluster = distributed.LocalCluster(n_workers=self.local_workers, threads_per_worker=1, processes=True,
                                               dashboard_address=None, silence_logs=logging.ERROR)
        with cluster, distributed.Client(cluster) as client:
            yield client


def _dask():
    try:
        import dask.distributed as distributed
    except ImportError:
        raise DependencyError("running on Dask needs dask.distributed: pip install 'ropekit[dask]'") from None
    return distributed
