"""The solvers run BLAS on one thread (ropekit/threads.py) and give the caller's setting back."""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from ropekit.scene import scene_from_dict
from ropekit.solvers.dynamic import solve_dynamic
from ropekit.solvers.static import solve_static


def _blas_threads() -> list[int]:
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def _rope(kind: str) -> dict:
    return {
        "scene": {"name": "threads", "gravity": [0, 0, -9.81]},
        "materials": {"rubber": {"youngs_modulus": 20e6, "poisson_ratio": 0.45, "density": 1200}},
        "rods": {"rope": {
            "material": "rubber", "elements": 4, "section": {"shape": "circle", "diameter": 0.01},
            "centerline": {"kind": "line", "start": [0, 0, 0], "end": [0.5, 0, 0], "up": [0, 1, 0]},
        }},
        "constraints": [{"kind": "clamp", "rod": "rope", "at": "start"}],
        "analysis": {"kind": kind, **({"duration": 0.04, "fps": 50} if kind == "dynamic" else {})},
    }


def test_a_dynamic_run_has_one_blas_thread_and_restores_the_callers():
    scene = scene_from_dict(_rope("dynamic"))
    seen = []
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        solve_dynamic(scene.model, scene.analysis.settings, on_step=lambda state, info: seen.extend(_blas_threads()))
        after = _blas_threads()
    assert before  # numpy's BLAS at least
    assert seen and set(seen) == {1}
    assert after == before


def test_a_static_solve_restores_the_callers_blas_threads():
    scene = scene_from_dict(_rope("static"))
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        result = solve_static(scene.model, scene.analysis.settings)
        assert _blas_threads() == before
    assert np.isfinite(result.q[-1]).all()
