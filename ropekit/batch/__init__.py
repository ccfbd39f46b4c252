"""Batches: a base scene and its variations run as jobs in parallel, on a local process pool or a
Dask cluster, each into its own folder, with an index of every job's parameters, status and key
results. See docs/batch.md.

The names are imported on first use: `ropekit batch` starts the local pool's fork server (from
`.executors`, which needs no solver) before it loads the batch, which imports the solvers.
"""

from ..lazy import exports

_MODULES = {
    ".executors": ["DaskCluster", "ExecutorError", "LocalPool"],
    ".runner": ["BatchResult", "JobResult", "run_batch", "run_scenes"],
    ".spec": ["Batch", "BatchError", "Job", "batch_from_dict", "load_batch"],
}
__getattr__, __dir__, __all__ = exports(__name__, _MODULES)
