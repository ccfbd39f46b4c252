"""The `ropekit` command line: `ropekit run SCENE.toml`, `ropekit check SCENE.toml`,
`ropekit batch BATCH.toml`, `ropekit bake RESULT_DIR`, `ropekit preview RESULT_DIR`,
`ropekit log RESULT_DIR` and `ropekit demo`.

Exit status: 0 on success, 2 for bad input (a scene or model that cannot be built, or a usage
error), 1 when the solver fails (after writing the converged steps) or the outputs cannot be
written, 130 when interrupted (Ctrl-C) and 143 when terminated (SIGTERM, which stops a command as
Ctrl-C does: temporary files removed, a batch's index written). Errors are one line on stderr,
"ropekit: error: ...".
"""

from __future__ import annotations

import argparse
import atexit
import dataclasses
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, NoReturn

from . import __version__
from .bake.choices import CURVE_KINDS, JOINT_PLACEMENTS, STAGE_FORMATS, UP_AXES
from .errors import BakeError, ConvergenceError, ModelError, RopekitError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # 128 + SIGINT, 128 + SIGTERM, as shells report them


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is, so that it stops the way Ctrl-C stops it."""


def _terminate(signum: int, frame) -> NoReturn:
    raise Terminated


@contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises Terminated while the command runs; by default it ends the process at once,
    leaving temporary files and an out-of-date batch index. Only in the main thread (where Python
    runs signal handlers), and not where SIGTERM is ignored."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is signal.SIG_IGN:
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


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
    run.add_argument("--json", action="store_true",
                     help="progress as JSON lines on stdout (one object per frame or load step, then an "
                          "\"end\" object), for scripts; nothing else is printed but errors")
    run.add_argument("--mcap", action=argparse.BooleanOptionalAction, default=None,
                     help="write the run log DIR/run.mcap (default: the scene's [output] mcap, true)")
    run.add_argument("--preview", action=argparse.BooleanOptionalAction, default=None,
                     help="render a preview into DIR/preview (default: the scene's [output] preview)")
    run.set_defaults(handler=_run)

    _batch_parser(commands)
    check = commands.add_parser("check", help="check a scene file without solving it")
    check.add_argument("scene", metavar="SCENE.toml", help="the scene file")
    check.set_defaults(handler=_check)
    _bake_parser(commands)
    _preview_parser(commands)
    log = commands.add_parser("log", help="list the channels and metadata of a run log (run.mcap)")
    log.add_argument("path", metavar="RESULT_DIR|FILE.mcap", help="a run folder or an MCAP file")
    log.set_defaults(handler=_log)

    demo = commands.add_parser(
        "demo", help="run the demo: a swung, twisted rope draped over a sphere and coiled on the ground",
        description="Simulate the packaged demo scene (ropekit/data/demo.toml) and bake it: a USD stage "
                    "(curves and a skinned tube), a preview movie and an MCAP run log. About a minute on "
                    "2 cores.")
    demo.add_argument("-o", "--output", metavar="DIR", help="output folder (default: out/demo)")
    demo.add_argument("--quick", action="store_true",
                      help="half a second at low resolution, in seconds (a smoke test)")
    demo.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    demo.set_defaults(handler=_demo)
    return parser


def _numbers(count: int):
    """An argparse type: `count` comma-separated numbers, e.g. 1,0.5,0."""

    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(x) for x in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count:
            raise argparse.ArgumentTypeError(f"expected {count} comma-separated numbers, got {text!r}")
        return values

    return parse


def _preview_parser(commands) -> None:
    from .preview.options import FIELDS, MODES, MOVIE_FORMATS

    preview = commands.add_parser(
        "preview", help="render PNG frames and a movie of an earlier run, off screen",
        description="Render the result of `ropekit run` off screen (no display or GPU needed). Options default "
                    "to the scene's [output.render] settings.")
    preview.add_argument("result", metavar="RESULT_DIR", help="the output folder of `ropekit run`")
    preview.add_argument("-o", "--output", metavar="DIR", help="the preview folder (default: RESULT_DIR/preview)")
    preview.add_argument("--fps", type=float, metavar="FPS", help="frames per second (default: the run's)")
    preview.add_argument("--width", type=int, metavar="PX", help="image width in pixels")
    preview.add_argument("--height", type=int, metavar="PX", help="image height in pixels")
    preview.add_argument("--movie", choices=MOVIE_FORMATS, help="the movie next to the frames")
    preview.add_argument("--frames", action=argparse.BooleanOptionalAction, default=None,
                         help="write every frame as a PNG")
    preview.add_argument("--mode", choices=MODES, help="an animation, a still or a turntable")
    preview.add_argument("--frame", type=int, metavar="N", help="the time sample of a still or turntable")
    preview.add_argument("--turntable-seconds", type=float, metavar="S", help="duration of one turn")
    preview.add_argument("--camera", type=_numbers(3), metavar="X,Y,Z", help="camera position [m]")
    preview.add_argument("--direction", type=_numbers(3), metavar="X,Y,Z",
                         help="direction from the target to an automatically framed camera")
    preview.add_argument("--look-at", type=_numbers(3), metavar="X,Y,Z", help="the point the camera looks at [m]")
    preview.add_argument("--up", type=_numbers(3), metavar="X,Y,Z", help="up on screen")
    preview.add_argument("--background", type=_numbers(3), metavar="R,G,B", help="background colour in [0, 1]")
    preview.add_argument("--grid", action=argparse.BooleanOptionalAction, default=None, help="a ground grid")
    preview.add_argument("--stripes", action=argparse.BooleanOptionalAction, default=None,
                         help="a stripe along the tubes that shows their twist")
    preview.add_argument("--color-by", choices=FIELDS, help="colour the tubes by a result field")
    preview.add_argument("--color-range", type=_numbers(2), metavar="LOW,HIGH", help="the colour bar's range")
    preview.add_argument("--samples", type=int, metavar="N", help="tube rings per element")
    preview.add_argument("--sides", type=int, metavar="N", help="segments around a round section")
    preview.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    preview.set_defaults(handler=_preview)


def _batch_parser(commands) -> None:
    batch = commands.add_parser(
        "batch", help="run the variations of a base scene as parallel jobs, with an index of their results",
        description="Expand BATCH.toml (a base scene plus [set], [grid] and [random] variations; see "
                    "docs/batch.md) into jobs and run them in parallel, each into DIR/jobs/<id>/, with "
                    "DIR/index.csv and DIR/index.json listing every job's parameters, status, wall time "
                    "and key results. Exit status 0 when every job completed, 1 when any failed.")
    batch.add_argument("batch", metavar="BATCH.toml", help="the batch file")
    batch.add_argument("-o", "--output", metavar="DIR", help="output folder (default: the batch's output, "
                                                             "out/<name>)")
    batch.add_argument("-j", "--workers", type=int, metavar="N",
                       help="local worker processes (default: all cores)")
    where = batch.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on the running Dask cluster at this "
                                                                      "scheduler address")
    where.add_argument("--dask-local", type=int, metavar="N",
                       help="start a Dask LocalCluster of N worker processes for the batch")
    again = batch.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="skip the jobs that completed with the same scene; run failed and missing ones")
    again.add_argument("--overwrite", action="store_true", help="run every job again in a folder that holds "
                                                                "a batch")
    batch.add_argument("--list", action="store_true", help="list the jobs and their parameters; run nothing")
    talk = batch.add_mutually_exclusive_group()
    talk.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    talk.add_argument("--json", action="store_true",
                      help="progress as JSON lines on stdout (start, one per finished job, end)")
    batch.set_defaults(handler=_batch)


def _bake_parser(commands) -> None:
    bake = commands.add_parser(
        "bake", help="write the USD stage (or one frame as a mesh file) of an earlier run, without solving",
        description="Bake the result of `ropekit run` again with other options. Options default to the "
                    "scene's [output] and [output.bake] settings.")
    bake.add_argument("result", metavar="RESULT_DIR", help="the output folder of `ropekit run`")
    bake.add_argument("-o", "--output", metavar="FILE",
                      help="the stage to write, .usda, .usdc or .usdz (default: RESULT_DIR/<name>.<format>)")
    bake.add_argument("--format", choices=STAGE_FORMATS, help="stage format when no --output is given")
    bake.add_argument("--curves", choices=CURVE_KINDS,
                      help="centerlines as BasisCurves: cubic Bezier, Catmull-Rom or B-spline, linear, or none")
    bake.add_argument("--skin", action=argparse.BooleanOptionalAction, default=None,
                      help="the tube as a UsdSkel skinned mesh")
    bake.add_argument("--mesh", action=argparse.BooleanOptionalAction, default=None,
                      help="the tube as a mesh with time-sampled points")
    bake.add_argument("--samples", type=int, metavar="N", help="samples (tube rings, curve points) per element")
    bake.add_argument("--sides", type=int, metavar="N", help="segments around a round section")
    bake.add_argument("--joints", choices=JOINT_PLACEMENTS, help="a skeleton joint at every sample or node")
    bake.add_argument("--up-axis", choices=UP_AXES, help="the stage's up axis (the data is rotated)")
    bake.add_argument("--meters-per-unit", type=float, metavar="M", help="the stage's length unit, e.g. 0.01")
    bake.add_argument("--fps", type=float, metavar="FPS", help="time codes per second")
    bake.add_argument("--stripes", action=argparse.BooleanOptionalAction, default=None,
                      help="a stripe texture that shows the twist")
    bake.add_argument("--clip-frames", type=int, metavar="N",
                      help="a groom's curves in value-clip layers of N time samples each, beside the stage")
    bake.add_argument("--export", metavar="FILE",
                      help="instead of a stage, write the tubes of one frame to FILE (.glb, .obj or .ply)")
    bake.add_argument("--frame", type=int, default=-1, metavar="N",
                      help="the time sample for --export (default: the last; negative counts from the end)")
    bake.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    bake.set_defaults(handler=_bake)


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
    from .scene import load_scene

    scene = load_scene(args.scene)
    if args.mcap is not None or args.preview is not None:
        scene = dataclasses.replace(scene, output=dataclasses.replace(
            scene.output, mcap=scene.output.mcap if args.mcap is None else args.mcap,
            preview=scene.output.preview if args.preview is None else args.preview))
    out = args.output if args.output is not None else scene.output.dir
    return _solve(scene, args.scene, out, args.quiet, args.command_line, json_lines=args.json)


def _demo(args: argparse.Namespace) -> int:
    from .demo import DEMO_OUTPUT, demo_scene
    from .preview.gl import probe

    say = (lambda text: None) if args.quiet else (lambda text: print(text, flush=True))
    out = Path(args.output if args.output is not None else DEMO_OUTPUT)
    if out.exists() and not out.is_dir():
        raise ModelError(f"{out}: exists and is not a folder; give -o a folder")
    reason = probe()  # without off-screen OpenGL the demo still simulates, bakes and logs
    if reason is not None:
        print(f"ropekit: warning: no preview: cannot render on this machine: {reason}", file=sys.stderr)
    scene = demo_scene(quick=args.quick, preview=reason is None)
    _solve(scene, "the demo" + (" (quick)" if args.quick else ""), out, args.quiet, args.command_line)
    stage = out / f"{scene.output.usd_name}.{scene.output.bake.format}"
    say(f"the demo is in {out}/:")
    say(f"  {stage}  USD stage (curves, skinned tube, sphere, ground): open it in Houdini, Blender, "
        "Maya, Omniverse or usdview")
    if scene.output.preview:
        say(f"  {out}/preview/preview.mp4  preview movie (and its frames, frame_*.png)")
    say(f"  {out}/run.mcap  run log: open it in Foxglove (foxglove.dev)")
    say(f"  {out}/result.npz, {out}/summary.json  the simulation's results")
    return EXIT_OK


def _solve(scene, label: str, out, quiet: bool, command_line: list[str], json_lines: bool = False) -> int:
    """Run `scene` into `out` with progress on the terminal (`ropekit run` and `ropekit demo`), or
    as JSON lines on stdout."""
    from .preview.outputs import PREVIEW_DIR
    from .progress import JsonLines, RunMeter
    from .run import RESULT_FILE, SUMMARY_FILE, run_scene
    from .runlog import RUN_LOG

    if json_lines:
        return _solve_json(scene, out, command_line, JsonLines(sys.stdout))
    say = (lambda text: None) if quiet else (lambda text: print(text, flush=True))
    say(f"running {label}: {_describe(scene)}")

    def progress(load_factor: float, info: dict) -> None:
        residuals = info.get("residuals") or [float("nan")]
        say(f"  load factor {load_factor:.4f}: {_plural(info.get('iterations', 0), 'iteration')}, "
            f"residual {residuals[-1]:.2e}")

    dynamic = scene.analysis.kind == "dynamic"
    meter = None if quiet or not dynamic else RunMeter(sys.stderr)
    start = time.perf_counter()
    try:
        try:
            run_scene(scene, out, progress=meter if dynamic else progress, command=command_line)
        finally:
            if meter is not None:
                meter.close()
    except ConvergenceError:
        say(f"failed; converged steps written to {out}/{RESULT_FILE} and {out}/{SUMMARY_FILE}")
        raise
    log = f", {out}/{RUN_LOG}" if scene.output.mcap else ""
    say(f"completed in {time.perf_counter() - start:.2f} s: {out}/{RESULT_FILE}, {out}/{SUMMARY_FILE}{log}")
    if scene.output.usd:
        say(f"baked {out}/{scene.output.usd_name}.{scene.output.bake.format}")
    if scene.output.preview:
        say(f"rendered the preview into {out}/{PREVIEW_DIR}")
    return EXIT_OK


def _solve_json(scene, out, command_line: list[str], emit) -> int:
    """`ropekit run --json`: a "frame" (dynamics) or "load_step" event per report, then "end"."""
    from .run import run_scene

    start = time.perf_counter()

    def progress(value: float, info: dict) -> None:
        elapsed = time.perf_counter() - start
        if scene.analysis.kind == "dynamic":
            emit({"event": "frame", "t": value, "duration": info.get("duration"), "frame": info.get("frame"),
                  "frames": info.get("frames"), "steps": info.get("steps"),
                  "iterations": info.get("total_iterations"), "elapsed": elapsed})
        else:
            residuals = info.get("residuals") or [None]
            emit({"event": "load_step", "load_factor": value, "iterations": info.get("iterations"),
                  "residual": residuals[-1], "elapsed": elapsed})

    status, message = "completed", ""
    try:
        run_scene(scene, out, progress=progress, command=command_line)
    except ConvergenceError as exc:
        status, message = "failed", str(exc)
        raise
    finally:
        emit({"event": "end", "status": status, "message": message, "folder": str(out),
              "wall_seconds": time.perf_counter() - start})
    return EXIT_OK


def _batch(args: argparse.Namespace) -> int:
    # only the executors before the fork server starts: the batch's names import the solvers
    # (numba and scipy, 0.3 s), which the server imports at the same time on the other core
    from .batch import DaskCluster, LocalPool

    for flag, value in (("--workers", args.workers), ("--dask-local", args.dask_local)):
        if value is not None and value < 1:
            raise ModelError(f"{flag} must be at least 1, got {value}")
    if args.workers is not None and (args.scheduler or args.dask_local):
        raise ModelError("--workers is for the local pool; a Dask cluster has its own workers")
    executor = DaskCluster(args.scheduler, args.dask_local) if args.scheduler or args.dask_local \
        else LocalPool(args.workers)
    if not args.list:
        executor.start()  # the workers' fork server loads ropekit while this process loads the batch
    from .batch import load_batch, run_batch
    from .progress import BatchMeter, JsonLines, duration_text

    batch = load_batch(args.batch)
    if args.list:
        for job in batch.jobs:
            params = ", ".join(f"{key} = {value!r}" for key, value in job.params.items())
            print(f"{job.id}  {params}" if params else job.id)
        return EXIT_OK
    say = (lambda text: None) if args.quiet or args.json else (lambda text: print(text, flush=True))
    meter = None if args.quiet or args.json else BatchMeter(sys.stderr)
    emit = JsonLines(sys.stdout) if args.json else meter

    def progress(event: dict) -> None:
        if event["event"] == "start":
            skipped = f", {event['skipped']} done already" if event["skipped"] else ""
            say(f"batch {event['batch']!r}: {_plural(event['jobs'], 'job')}{skipped}; running "
                f"{event['to_run']} on {event['executor']} into {event['folder']}")
        elif event["event"] == "job" and event["status"] != "completed" and meter is not None:
            meter.note(f"  {event['id']} failed: {event['message']}")
        if emit is not None:
            emit(event)

    try:
        result = run_batch(batch, args.output, executor=executor, resume=args.resume, overwrite=args.overwrite,
                           progress=progress)
    finally:
        if meter is not None:
            meter.close()
    failed = result.count("failed")
    say(f"{result.count('completed')} completed, {failed} failed ({result.ran} run, {result.skipped} skipped) "
        f"in {duration_text(meter.elapsed()) if meter else '?'}: {result.folder}/index.csv")
    return EXIT_FAILED if failed else EXIT_OK


def _bake(args: argparse.Namespace) -> int:
    from .bake.outputs import bake_scene, export_frame
    from .result import load_run

    say = (lambda text: None) if args.quiet else (lambda text: print(text, flush=True))
    if args.export is not None and (args.output is not None or args.format is not None):
        raise BakeError("--export writes a mesh file instead of a stage; give it without --output and --format")
    if args.output is not None and args.format is not None:
        raise BakeError("give --output FILE (its extension sets the format) or --format, not both")
    run = load_run(args.result)
    options = run.scene.output.bake.with_changes(
        format=args.format, curves=args.curves, skin=args.skin, mesh=args.mesh, samples=args.samples,
        sides=args.sides, joints=args.joints, up_axis=args.up_axis, meters_per_unit=args.meters_per_unit,
        fps=args.fps, stripes=args.stripes, clip_frames=args.clip_frames)
    start = time.perf_counter()
    if args.export is not None:
        export_frame(run.trajectory, args.export, args.frame, options)
        say(f"wrote frame {args.frame % len(run.trajectory)} of {args.result} to {args.export} "
            f"in {time.perf_counter() - start:.2f} s")
        return EXIT_OK
    path = bake_scene(run.folder, run.scene, run.trajectory, options, args.output)
    say(f"baked {len(run.trajectory)} samples of {args.result} to {path} in {time.perf_counter() - start:.2f} s")
    return EXIT_OK


def _preview(args: argparse.Namespace) -> int:
    from .preview.gl import require_gl
    from .preview.outputs import PREVIEW_DIR, check_folder, preview_scene
    from .result import load_run

    say = (lambda text: None) if args.quiet else (lambda text: print(text, flush=True))
    run = load_run(args.result)
    options = run.scene.output.render.with_changes(
        fps=args.fps, width=args.width, height=args.height, movie=args.movie, frames=args.frames, mode=args.mode,
        frame=args.frame, turntable_seconds=args.turntable_seconds, camera_position=args.camera,
        camera_direction=args.direction, look_at=args.look_at, view_up=args.up, background=args.background,
        grid=args.grid, stripes=args.stripes, color_by=args.color_by, color_range=args.color_range,
        samples=args.samples, sides=args.sides)
    folder = Path(args.output) if args.output is not None else run.folder / PREVIEW_DIR
    check_folder(folder)  # bad input first: the render probe takes a second
    require_gl()
    start = time.perf_counter()
    done = preview_scene(run.folder, run.scene, run.trajectory, options, folder)
    files = [f"{_plural(len(done.frames), 'PNG frame')}"] + ([done.movie.name] if done.movie else [])
    say(f"rendered {_plural(len(done.timeline.samples), 'frame')} of {args.result} ({done.timeline.mode}, "
        f"{options.width}x{options.height}) to {folder}: {', '.join(files)} in {time.perf_counter() - start:.2f} s")
    return EXIT_OK


def _log(args: argparse.Namespace) -> int:
    from .runlog import describe, read_run_log

    print("\n".join(describe(read_run_log(args.path))))
    return EXIT_OK


def _error(message: str) -> None:
    print(f"ropekit: error: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `ropekit` console script and of `python -m ropekit`."""
    args = _parser().parse_args(argv)
    args.command_line = ["ropekit", *(sys.argv[1:] if argv is None else argv)]  # for the run log
    try:
        with _terminate_as_interrupt():
            return args.handler(args)
    except ModelError as exc:  # SceneError included
        _error(exc)
        return EXIT_BAD_INPUT
    except RopekitError as exc:  # ConvergenceError and any later runtime failure
        _error(exc)
        return EXIT_FAILED
    except BrokenPipeError:  # the reader stopped listening (`ropekit batch --list | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:
        _error(f"{exc.filename + ': ' if exc.filename else ''}{exc.strerror or exc}")
        return EXIT_FAILED
    except Terminated:
        _error("terminated")
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        _error("interrupted")
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug: one line unless asked for the traceback
        if args.traceback:
            raise
        _error(f"internal error: {type(exc).__name__}: {exc} (rerun with --traceback to report it)")
        return EXIT_FAILED


def console() -> NoReturn:
    """The `ropekit` command: main(), then its exit handlers, then leave without the
    interpreter's teardown, which spends 0.1 s collecting numba's compiler and every module's
    objects once a solver has been loaded. Everything ropekit writes is closed (and renamed into
    place) before main returns; only the standard streams are left to flush."""
    code = main()
    atexit._run_exitfuncs()  # multiprocessing's clean-up (its temporary folder) among them
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader that has gone, a stream closed already
            pass
    os._exit(code)


if __name__ == "__main__":
    console()
