"""The `ropekit` command line: `ropekit run SCENE.toml` and `ropekit check SCENE.toml`.

Exit status: 0 on success, 2 for bad input (a scene or model that cannot be built, or a usage
error), 1 when the solver fails (after writing the converged steps) or the outputs cannot be
written. Errors are one line on stderr, "ropekit: error: ...".
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from . import __version__
from .errors import ConvergenceError, ModelError, RopekitError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ropekit", description="Simulate geometrically exact rods from scene files.")
    parser.add_argument("--version", action="version", version=f"ropekit {__version__}")
    parser.add_argument("--traceback", action="store_true",
                        help="show the Python traceback of unexpected errors (for bug reports)")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="solve a scene and write result.npz and summary.json")
    run.add_argument("scene", metavar="SCENE.toml", help="the scene file")
    run.add_argument("-o", "--output", metavar="DIR", help="output folder (default: the scene's output.dir)")
    run.add_argument("-q", "--quiet", action="store_true",
                     help="print nothing but errors (no progress of dynamic runs on stderr)")
    run.set_defaults(handler=_run)

    check = commands.add_parser("check", help="check a scene file without solving it")
    check.add_argument("scene", metavar="SCENE.toml", help="the scene file")
    check.set_defaults(handler=_check)
    return parser


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _describe(scene) -> str:
    model = scene.model
    elements = sum(r.elements for r in model.rods)
    return (f"scene {scene.name!r}: {_plural(len(model.rods), 'rod')}, {_plural(elements, 'element')}, "
            f"{model.mesh.dof_count} DOFs, {_plural(len(model.constraints), 'constraint')}, "
            f"{_plural(len(model.loads), 'load')}, {_analysis(scene.analysis)}")


def _analysis(analysis) -> str:
    if analysis.kind == "dynamic":
        s = analysis.settings
        return f"dynamic analysis of {s.duration:g} s at {s.fps:g} fps ({s.integrator}, start {s.start})"
    return f"{analysis.kind} analysis"


def _check(args: argparse.Namespace) -> int:
    from .scene import load_scene

    scene = load_scene(args.scene)
    print(f"OK {args.scene}: {_describe(scene)}")
    return EXIT_OK


def _run(args: argparse.Namespace) -> int:
    from .run import RESULT_FILE, SUMMARY_FILE, run_scene
    from .scene import load_scene

    scene = load_scene(args.scene)
    out = args.output if args.output is not None else scene.output.dir
    say = (lambda text: None) if args.quiet else (lambda text: print(text, flush=True))
    say(f"running {args.scene}: {_describe(scene)}")

    def progress(load_factor: float, info: dict) -> None:
        residuals = info.get("residuals") or [float("nan")]
        say(f"  load factor {load_factor:.4f}: {_plural(info.get('iterations', 0), 'iteration')}, "
            f"residual {residuals[-1]:.2e}")

    dynamic = scene.analysis.kind == "dynamic"
    meter = None if args.quiet or not dynamic else _Meter(sys.stderr)
    start = time.perf_counter()
    try:
        try:
            run_scene(scene, out, progress=meter if dynamic else progress)
        finally:
            if meter is not None:
                meter.close()
    except ConvergenceError:
        say(f"failed; converged steps written to {out}/{RESULT_FILE} and {out}/{SUMMARY_FILE}")
        raise
    say(f"completed in {time.perf_counter() - start:.2f} s: {out}/{RESULT_FILE}, {out}/{SUMMARY_FILE}")
    return EXIT_OK


class _Meter:
    """The progress of a dynamic run on one line of `stream`: rewritten in place on a terminal,
    otherwise a line at every tenth of the duration."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.shown = -1.0 if self.tty else 0.0  # wall time (terminal) or tenth of the duration last shown
        self.width = 0
        self.text = ""

    def __call__(self, t: float, info: dict) -> None:
        duration = info.get("duration") or t or 1.0
        self.text = (f"  t = {t:.4g} / {duration:.4g} s, frame {info.get('frame', 0)}/{info.get('frames', 0)}, "
                     f"{_plural(info.get('steps', 0), 'step')}")
        if self.tty:
            now = time.perf_counter()
            if now - self.shown >= 0.1 or t >= duration:
                self.shown = now
                self.stream.write("\r" + self.text.ljust(self.width))
                self.width = len(self.text)
                self.stream.flush()
        else:
            tenth = math.floor(10.0 * t / duration + 1e-9)
            if tenth > self.shown:
                self.shown = tenth
                print(self.text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty and self.width:
            self.stream.write("\r" + self.text.ljust(self.width) + "\n")
            self.stream.flush()
            self.width = 0


def _error(message: str) -> None:
    print(f"ropekit: error: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `ropekit` console script and of `python -m ropekit`."""
    args = _parser().parse_args(argv)
    try:
        return args.handler(args)
    except ModelError as exc:  # SceneError included
        _error(exc)
        return EXIT_BAD_INPUT
    except RopekitError as exc:  # ConvergenceError and any later runtime failure
        _error(exc)
        return EXIT_FAILED
    except OSError as exc:
        _error(f"{exc.filename + ': ' if exc.filename else ''}{exc.strerror or exc}")
        return EXIT_FAILED
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except Exception as exc:  # a bug: one line unless asked for the traceback
        if args.traceback:
            raise
        _error(f"internal error: {type(exc).__name__}: {exc} (rerun with --traceback to report it)")
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
