"""Where a batch's jobs run: a local process pool (the default) or a Dask cluster.

Both run the same function, ropekit.batch.job.run_job, and yield (job id, Outcome) as jobs
finish, in whatever order they finish. A job whose worker dies (killed, out of memory) yields a
failed Outcome; it never stops the others. A local worker whose command dies ends too. Each job
runs on one thread: the local pool's workers start with numba, BLAS and OpenMP limited to one
thread, and run_job caps numba's threads itself on a cluster's workers, which were started by
someone else; so N single-threaded workers use N cores.

The local pool's workers, and those of a Dask LocalCluster, are forked from a fork server that
has imported ropekit and loaded the compiled kernels once (ropekit.batch.warm), so a worker
starts in milliseconds, where a spawned one spends most of a second on imports and its first job
a quarter of a second more on loading kernels. On macOS and Windows, workers are spawned.

dask.distributed is imported here only, and only when a Dask executor is asked for.
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection
import multiprocessing.forkserver
import os
import sys
import threading
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Iterator, Sequence

from ..errors import DependencyError, RopekitError
from .job import FAILED, Outcome, remove_folders, run_job

Call = tuple[str, dict, str]
"""The arguments of one run_job call: job id, scene document, source (for error messages)."""

SINGLE_THREAD = {name: "1" for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                        "MKL_NUM_THREADS")}
"""The environment of every worker process: one job per core, no oversubscription."""

WARM_MODULE = "ropekit.batch.warm"
"""What the fork server imports before it forks a worker of the local pool."""
SERVER_MARK = "ROPEKIT_FORK_SERVER"
"""Set in the fork server's environment only, where WARM_MODULE reads it (and takes it out)."""
DASK_PRELOAD = ("distributed", WARM_MODULE)
"""What it imports when it serves a Dask LocalCluster's workers (whichever starts it first)."""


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


def _has_fork_server() -> bool:
    """Whether workers are forked from a fork server here: where the platform has one, except
    on macOS, whose system libraries may start threads of their own (Python 3.14 chooses the
    same)."""
    return sys.platform != "darwin" and "forkserver" in multiprocessing.get_all_start_methods()


def _fork_server(preload: Sequence[str]) -> bool:
    """Start this process's fork server if it is not running, importing the modules `preload`
    (only the first start's list counts), in the workers' environment; whether the platform has
    one. Workers are forked from it, never from the caller: a child forked from the caller would
    inherit the caller's numba and BLAS threads in whatever state they are, where the server is a
    fresh single-threaded process."""
    if not _has_fork_server():
        return False
    multiprocessing.forkserver.set_forkserver_preload(list(preload))
    with _environment({**SINGLE_THREAD, SERVER_MARK: "1"}):  # the server's children inherit its environment
        multiprocessing.forkserver.ensure_running()
    return True


def _end_with_parent() -> None:
    """Started in each worker of the local pool: when the process that owns the pool dies (killed,
    out of memory), remove the worker's job folders and end the worker.

    Left alone, the workers would outlive it for good: each holds both ends of the pool's queues,
    so one blocks for ever writing a result that nobody reads, the others wait for its lock, and
    the fork server stays up as long as any of them does. (A Dask LocalCluster's workers end by
    themselves, at once, before a watcher like this one could remove their jobs' folders.)"""
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch() -> None:
        multiprocessing.connection.wait([parent.sentinel])  # readable once the parent is gone
        remove_folders(os.getpid())
        os._exit(1)

    threading.Thread(target=watch, name="ropekit-parent-watch", daemon=True).start()


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """End the pool's workers now, where shutting the pool down would wait for their running jobs,
    and remove those jobs' folders."""
    processes = list((pool._processes or {}).values())  # no public way before Python 3.14's terminate_workers
    for process in processes:
        process.terminate()
    for process in processes:
        process.join()
        remove_folders(process.pid)


class LocalPool:
    """`workers` processes on this machine (default: all cores), forked from a fork server that
    has loaded ropekit (see the module's docstring)."""

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise ValueError(f"workers must be a whole number of at least 1, got {workers!r}")
        self.workers = workers or os.cpu_count() or 1

    def describe(self) -> str:
        return f"a local pool of {self.workers} worker{'s' if self.workers != 1 else ''}"

    def start(self) -> bool:
        """Start the fork server now, so that it loads ropekit while the caller does other work
        (loading the batch); otherwise the first job starts it. Once started, it serves every
        later pool of this process. Whether there is one (else workers are spawned)."""
        return _fork_server([WARM_MODULE])

    def run(self, calls: Sequence[Call]) -> Iterator[tuple[str, Outcome]]:
        if not calls:
            return
        context = multiprocessing.get_context("forkserver" if self.start() else "spawn")
        pool = ProcessPoolExecutor(min(self.workers, len(calls)), mp_context=context, initializer=_end_with_parent)
        try:
            with _environment(SINGLE_THREAD):  # spawned workers start as jobs are submitted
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
        except BaseException:  # an interrupt, or the caller stopped reading: nobody wants the running jobs
            _stop_workers(pool)
            raise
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

    def start(self) -> bool:
        """For a LocalCluster, start the fork server its workers will be forked from now, so that
        it loads distributed and ropekit while the caller does other work; whether it did."""
        return self.local_workers is not None and _fork_server(DASK_PRELOAD)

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
        import dask  # imported with dask.distributed

        settings = {
            # the workers' statistical profiler samples every 10 ms: a quarter more time per job here
            "distributed.worker.profile.enabled": False,
            # the scheduler's, nannies' and workers' periodic checks (event-loop ticks every 20 ms,
            # worker memory every 100 ms, system load every 500 ms) share the cores with the jobs:
            # less often, a batch took 3% less time (median of 7 paired runs; 1% more to 16% less)
            "distributed.admin.tick.interval": "500ms",
            "distributed.worker.memory.monitor-interval": "1s",
            "distributed.admin.system-monitor.interval": "2s",
        }
        if self.start():
            # forked from the warm server, a worker starts at once; spawned, it spends a second on
            # importing distributed and ropekit and a quarter more on loading kernels
            settings["distributed.worker.multiprocessing-method"] = "forkserver"
        with dask.config.set(settings), _environment(SINGLE_THREAD):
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
