"""Who gets the cores during a solve: numba's compiled kernels, not BLAS.

The solvers' BLAS and LAPACK calls are small (banded solves of a few hundred unknowns per rod,
3 x 3 and 14 x 14 products), and OpenBLAS's threads spin-wait for the next call for a while after
each one. Between calls they hold the cores that the parallel element kernel wants: on a
1,000-strand groom on 2 cores the kernel took 78 ms a call with BLAS on 2 threads and 46 ms with
BLAS on one, and the whole run 30% less time. So every solver entry point runs with BLAS
limited to one thread (threadpoolctl, at run time, for whatever BLAS numpy and scipy loaded),
and restores the caller's setting on return.
"""

from __future__ import annotations

from functools import lru_cache, wraps
from typing import Callable, TypeVar

F = TypeVar("F", bound=Callable)


@lru_cache(maxsize=1)
def _controller():
    """threadpoolctl's view of the loaded thread pools, found once (it walks the loaded
    libraries); imported on first use."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def blas_on_one_thread(func: F) -> F:
    """Run `func` with every BLAS library limited to one thread (nested calls are fine)."""

    @wraps(func)
    def limited(*args, **kwargs):
        with _controller().limit(limits=1, user_api="blas"):
            return func(*args, **kwargs)

    return limited  # type: ignore[return-value]
