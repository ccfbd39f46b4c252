"""Off-screen OpenGL: how VTK is told to render without a display, and a probe that finds out
whether it can render here at all.

Without a display VTK first tries X and then falls back to EGL (Mesa's llvmpipe renders on
the CPU); naming the EGL window up front skips the failed X attempt and its warning. With no
working GL at all VTK does not raise: it kills the process (SIGSEGV). So the first render is
tried in a child process, and only a child that renders a real image clears the way.
"""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys

from ..errors import RenderError

INSTALL_HINT = "on Debian or Ubuntu: apt-get install libegl1 libgl1-mesa-dri"

_PROBE = """
import numpy as np
import pyvista as pv
plotter = pv.Plotter(off_screen=True, window_size=(48, 32))
plotter.set_background((0.0, 0.0, 0.0))
plotter.add_mesh(pv.Sphere(), color=(1.0, 1.0, 1.0))
image = plotter.screenshot(return_img=True)
plotter.close()
if image.shape != (32, 48, 3) or image.max() < 100:
    raise SystemExit("the test render came out black")
print(plotter.ren_win.GetClassName() if plotter.ren_win is not None else "rendered")
"""


def configure_environment() -> None:
    """Point VTK at EGL when there is no display (X or Wayland); an explicit setting wins.
    Call before the first VTK render window is made."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


@functools.cache
def probe() -> str | None:
    """None when a child process renders a small image off screen, else why it did not (one
    line). Cached: the answer holds for the life of the process."""
    configure_environment()
    return try_render()


def try_render(env: dict[str, str] | None = None, timeout: float = 120.0) -> str | None:
    """Render a small image in a child process with environment `env` (default this
    process's): None if it came out, else why not (one line)."""
    try:
        child = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=timeout,
                               env=os.environ.copy() if env is None else env)
    except subprocess.TimeoutExpired:
        return f"a test render did not finish within {timeout:g} s"
    except OSError as exc:
        return f"cannot start a test render: {exc}"
    if child.returncode == 0:
        return None
    if child.returncode < 0:
        try:
            name = signal.Signals(-child.returncode).name
        except ValueError:
            name = f"signal {-child.returncode}"
        return f"a test render crashed ({name}): no working OpenGL ({INSTALL_HINT})"
    lines = [line for line in (child.stderr or child.stdout).strip().splitlines() if line.strip()]
    last = lines[-1] if lines else f"exit status {child.returncode}"
    if "No module named" in last:
        return f"{last} (pip install pyvista vtk)"
    return f"a test render failed: {last} ({INSTALL_HINT})"


def require_gl() -> None:
    """Raise RenderError unless off-screen rendering works here (see probe)."""
    reason = probe()
    if reason is not None:
        raise RenderError(f"cannot render a preview on this machine: {reason}")
