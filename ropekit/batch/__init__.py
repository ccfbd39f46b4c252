"""Batches: a base scene and its variations run as jobs in parallel, on a local process pool or a
Dask cluster, each into its own folder, with an index of every job's parameters, status and key
results. See docs/batch.md."""

from .executors import DaskCluster, ExecutorError, LocalPool
from .runner import BatchResult, JobResult, run_batch, run_scenes
from .spec import Batch, BatchError, Job, batch_from_dict, load_batch

__all__ = [
    "Batch", "BatchError", "BatchResult", "DaskCluster", "ExecutorError", "Job", "JobResult", "LocalPool",
    "batch_from_dict", "load_batch", "run_batch", "run_scenes",
]
