"""Output lands exactly on the frame times with adaptive steps; a failed run raises
ConvergenceError carrying the frames computed so far."""

from __future__ import annotations

import re

import numpy as np
import pytest
from dynamics_models import STEEL, pendulum_rope
from scipy.spatial.transform import Rotation

import ropekit as rk


def test_frames_land_exactly_on_k_over_fps_with_adaptive_steps():
    """The swinging rope (pinned, released horizontally) for 1 s at 24 fps with adaptive steps
    limited to 1/100 s, a limit that does not divide the frame interval, so steps must be cut to
    land on the frames.

    SOURCE: the contract of DynamicSettings.fps: frames at exactly t_k = k / fps, k = 0 ..
    floor(duration * fps).
    TOLERANCE: exact equality of the time array with k / 24 (floats); the step sizes must vary
    (adaptive, at least a factor 2 between the smallest and the largest) and add up to the
    duration within 1e-12 s; every frame time is the end of a step within 1e-12 s.
    """
    fps, duration = 24.0, 1.0
    traj = rk.solve_dynamic(pendulum_rope(10), rk.DynamicSettings(duration=duration, fps=fps, dt_max=0.01))
    dts = np.array([s["dt"] for s in traj.steps])
    ends = np.array([s["time"] for s in traj.steps])
    print(f"\nframes at k/fps: {len(traj.time)} frames, {len(dts)} steps, dt in [{dts.min():.2e}, {dts.max():.2e}] s, "
          f"sum of dt - duration = {dts.sum() - duration:.1e} s")
    assert traj.status == "completed"
    assert np.array_equal(traj.time, np.arange(25) / fps)
    assert traj.q.shape[0] == traj.qdot.shape[0] == traj.qddot.shape[0] == len(traj.time)
    for key in ("energy/kinetic", "energy/strain", "energy/gravity", "energy/driver_work"):
        assert traj.series[key].shape == traj.time.shape
    assert dts.max() >= 2.0 * dts.min()
    assert abs(dts.sum() - duration) <= 1e-12
    assert np.abs(ends[None, :] - traj.time[1:, None]).min(axis=1).max() <= 1e-12


def _turning_cantilever():
    """A steel cantilever under gravity, at rest in its static sag, whose clamp holds still until
    t = 0.3 s and then turns 90 degrees about z in 0.1 s (linear keyframes)."""
    quarter = Rotation.from_euler("z", 90, degrees=True).as_quat()[[3, 0, 1, 2]]
    keys = rk.Keyframes([0.0, 0.3, 0.4], rotations=[[1, 0, 0, 0], [1, 0, 0, 0], quarter], interpolation="linear")
    rod = rk.Rod("beam", rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1]), rk.circle(0.02), STEEL, 8)
    return rk.Model([rod], [rk.Clamp("beam", "start", motion=keys)], gravity=[0.0, 0.0, -9.81])


def test_failed_run_raises_with_the_frames_so_far():
    """Impossible settings: one Newton iteration per step (max_iterations = 1) and no step below
    1 ms (dt_min). The cantilever at rest converges in one iteration per step until its clamp
    starts to turn at t = 0.3 s; then no step of at least 1 ms can converge in one iteration and
    the run must fail there.

    SOURCE: the contract of solve_dynamic: on final failure it raises ConvergenceError whose
    message names the time and whose `.result` is the trajectory of the frames completed.
    TOLERANCE: exact: status "failed", frames at k / 30 up to the failure, the failure time in
    the message at or after the last frame and less than one frame later, at or after 0.3 s
    (nothing moves before), and the frames bit-identical to a run that stops at 0.3 s with the
    same settings (the result holds the frames actually computed, not a recomputation).
    """
    model = _turning_cantilever()
    settings = rk.DynamicSettings(duration=1.0, fps=30, start="static", max_iterations=1, dt_min=1e-3)
    with pytest.raises(rk.ConvergenceError) as caught:
        rk.solve_dynamic(model, settings)
    message = str(caught.value)
    result = caught.value.result
    match = re.search(r"failed at t = ([0-9.eE+-]+) s", message)
    print(f"\nfailed run: {message[:160]}...\n  result: status {result.status!r}, {len(result.time)} frames, "
          f"last at {result.time[-1]:.6g} s")
    assert match, message
    t_fail = float(match.group(1))
    assert "dt_min" in message
    assert isinstance(result, rk.Trajectory) and result.status == "failed"
    n = len(result.time)
    assert n >= 2
    assert np.array_equal(result.time, np.arange(n) / 30.0)
    assert result.time[-1] <= t_fail < result.time[-1] + 1.0 / 30.0
    assert t_fail >= 0.3 - 1e-9
    assert result.q.shape == (n, model.mesh.dof_count)
    assert result.qdot.shape == result.q.shape and result.qddot.shape == result.q.shape

    before = rk.solve_dynamic(model, rk.DynamicSettings(duration=result.time[-1], fps=30, start="static",
                                                         max_iterations=1, dt_min=1e-3))
    assert before.status == "completed"
    assert np.array_equal(before.time, result.time)
    assert np.array_equal(before.q, result.q)
