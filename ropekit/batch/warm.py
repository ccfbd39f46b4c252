"""Imported by the workers' fork server before it forks any worker: ropekit's modules, and
numba's code generator with the compiled kernels from numba's cache, loaded once by running a
tiny dynamic scene, so that every forked worker starts with them.

The fork server must stay single-threaded, or its children would inherit a thread pool whose
threads did not survive the fork. So the scene runs only where numba's parallel kernels start no
thread: one thread on the OpenMP layer (the work-queue layer starts one even for a single thread).
Elsewhere the server only imports.

The server ends when the command that started it closes its pipe, and nothing it holds needs
finalizing; it then leaves at once, without the interpreter's teardown (0.2 to 0.3 s with
numba's code generator loaded), during which it kept the command's stdout and stderr open and a
program reading them waited.
"""

from __future__ import annotations

import gc

_COLLECTING = gc.isenabled()
# The imports below and the scene create about 180,000 objects that live as long as the server.
# The collector, on, scans them again and again as they come (about 300 passes): the first job of
# a batch started 0.26 s later (medians of ten batches, 1.24 s against 0.98 s), and every batch
# waits for the server.
gc.disable()

import atexit  # noqa: E402
import os  # noqa: E402

import numba  # noqa: E402

from .. import run  # noqa: E402, F401  (the solvers, when the scene does not run)
from .executors import SERVER_MARK  # noqa: E402
from .job import COMPLETED, run_job  # noqa: E402

SCENE = {
    "scene": {"name": "warm_up", "gravity": [0, 0, -9.81]},
    "materials": {"rubber": {"youngs_modulus": 20e6, "poisson_ratio": 0.45, "density": 1200}},
    "rods": {"rope": {"material": "rubber", "elements": 2, "section": {"shape": "circle", "diameter": 0.01},
                      "centerline": {"kind": "line", "start": [0, 0, 0], "end": [0.1, 0, 0], "up": [0, 1, 0]}}},
    "constraints": [{"kind": "pin", "rod": "rope", "at": "start"}],
    "analysis": {"kind": "dynamic", "duration": 0.01, "dt": 0.005, "fps": 100, "start": "rest"},
    "output": {"usd": False, "mcap": False},
}
"""A 2-element rope swinging for two steps: every kernel a dynamic run of a rope calls."""


def _threadless_layer() -> bool:
    """Select numba's OpenMP layer if parallel kernels can run on it without starting a thread:
    numba limited to one thread, no other layer asked for, OpenMP present (importing the layer
    starts no thread)."""
    if numba.config.NUMBA_NUM_THREADS != 1 or numba.config.THREADING_LAYER not in ("default", "omp"):
        return False
    try:
        from numba.np.ufunc import omppool  # noqa: F401
    except ImportError:
        return False
    numba.config.THREADING_LAYER = "omp"
    return True


def warm_up() -> bool:
    """Run the scene if it can run without a thread; whether it ran and completed."""
    layer = numba.config.THREADING_LAYER
    if not _threadless_layer():
        return False
    if run_job("warm_up", SCENE, "<warm-up>").status != COMPLETED:
        numba.config.THREADING_LAYER = layer  # OpenMP would not load: the workers choose their own
        return False
    return True


WARMED = warm_up()
"""Whether the scene ran (else the server has only imported)."""

# what is loaded now stays for the server's life: the collector leaves it alone from here on, in
# the server and in every worker forked from it (whose pages it would otherwise touch and copy)
gc.freeze()
if _COLLECTING:
    gc.enable()

if os.environ.pop(SERVER_MARK, None) == "1":  # this process is the fork server
    # its workers, forked later, neither see the mark nor run exit handlers (they leave by os._exit)
    atexit.register(os._exit, 0)
