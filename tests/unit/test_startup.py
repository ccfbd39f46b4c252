"""Start-up: the package and the command line load without the solvers or numpy (ropekit/lazy.py,
ropekit/bake/choices.py), and the local pool's fork server loads them once and stays
single-threaded (ropekit/batch/warm.py), so that forking workers from it is safe."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import ropekit
from ropekit.batch.executors import SERVER_MARK, SINGLE_THREAD


def _python(code: str, **env: str) -> str:
    environment = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**environment, **env}, check=True)
    return proc.stdout


def test_the_package_and_the_command_line_load_without_the_solvers_or_numpy():
    loaded = _python("import sys, ropekit, ropekit.cli, ropekit.batch, ropekit.bake, ropekit.batch.executors; "
                     "ropekit.cli._parser(); "
                     "print([m for m in ('numpy', 'numba', 'scipy', 'pxr', 'distributed') if m in sys.modules])")
    assert loaded.strip() == "[]"


def test_every_public_name_is_importable_from_the_package():
    for name in ropekit.__all__:
        assert getattr(ropekit, name).__name__ == name
        assert name in dir(ropekit)
    with pytest.raises(AttributeError, match="no attribute 'Rope'"):
        ropekit.Rope  # noqa: B018


WARM = ("import json, os, numba, ropekit.batch.warm as warm; "
        "print(json.dumps([warm.WARMED, len(os.listdir('/proc/self/task')), numba.config.THREADING_LAYER]))")


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts threads through /proc")
@pytest.mark.parametrize("env, warmed", [
    ({}, True),                                       # the pool's environment: the scene runs
    ({"NUMBA_NUM_THREADS": "2"}, False),              # a user's thread count: it would start threads
    ({"NUMBA_THREADING_LAYER": "workqueue"}, False),  # a user's layer: it starts a thread for one
])
def test_the_fork_server_warms_up_only_where_it_stays_single_threaded(env, warmed):
    try:
        from numba.np.ufunc import omppool  # noqa: F401
    except ImportError:
        warmed = False  # no OpenMP layer: the server only imports
    ran, threads, layer = json.loads(_python(WARM, **{**SINGLE_THREAD, **env}))
    assert threads == 1
    assert ran is warmed
    assert layer == ("omp" if warmed else env.get("NUMBA_THREADING_LAYER", "default"))


# an exit handler registered before the fork server's modules: it runs at a normal exit only
EXIT = ("import atexit, os, sys; atexit.register(lambda: print('torn down', flush=True)); "
        f"import ropekit.batch.warm; print(os.environ.get({SERVER_MARK!r}), flush=True)")


@pytest.mark.parametrize("server", [True, False], ids=["the fork server", "elsewhere"])
def test_the_fork_server_leaves_without_the_interpreter_teardown(server):
    """The fork server, marked by executors.SERVER_MARK in its environment, exits at once when
    its parent is done (a reader of the command's pipes no longer waits for its teardown); it
    takes the mark out, so that its workers do not inherit it. Any other process importing the
    module exits normally."""
    out = _python(EXIT, **SINGLE_THREAD, **({SERVER_MARK: "1"} if server else {})).splitlines()
    assert out == (["None"] if server else ["None", "torn down"])


COLLECTOR = ("import gc, json, ropekit.batch.warm; "
             "print(json.dumps([gc.isenabled(), gc.get_freeze_count(), len(gc.get_objects())]))")


def test_the_fork_server_collects_again_after_loading_and_freezes_what_it_loaded():
    """warm.py turns the collector off while it imports and warms up (it would scan the loaded
    objects about 300 times); the server, and every worker forked from it, must have it back on
    (a worker's cyclic garbage would pile up otherwise), with the loaded objects frozen out of
    its scans."""
    enabled, frozen, young = json.loads(_python(COLLECTOR, **SINGLE_THREAD))
    assert enabled is True
    assert frozen > 50_000  # numpy, scipy.sparse, numba and ropekit
    assert young < frozen / 10
