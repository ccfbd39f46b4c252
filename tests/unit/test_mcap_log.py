"""The run log DIR/run.mcap, written by every `ropekit run` and read back here with the `mcap`
reader (and `mcap-protobuf-support` to decode the Foxglove messages): its channels and schemas,
message counts and times against result.npz and summary.json, the geometry against the
Trajectory, the solver statistics, the metadata, identical bytes for identical runs, and
truncated files reported rather than crashed on."""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from scene_texts import cantilever_toml, swing_toml

import ropekit
from ropekit.bake.options import BakeOptions
from ropekit.bake.rods import bake_rods
from ropekit.bake.tube import sweep
from ropekit.cli import main
from ropekit.errors import RunLogError
from ropekit.result import load_run
from ropekit.runlog import SOLVER_SCHEMA, read_run_log, write_run_log
from ropekit.scene import scene_from_dict

SWING = swing_toml('probes = [{ rod = "rope", at = 0.2 }]')

STATIC = cantilever_toml("cantilever")


def run(folder: Path, text: str, *args: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.toml").write_text(text)
    assert main(["run", str(folder / "scene.toml"), "-o", str(folder / "out"), "-q", *args]) in (0, 1)
    return folder / "out"


@pytest.fixture(scope="module")
def swing(tmp_path_factory) -> Path:
    """A dynamic run: 6 frames (t = 0 .. 0.1 s at 50 fps) and its adaptive steps."""
    return run(tmp_path_factory.mktemp("swing"), SWING)


def messages(path: Path, topic: str) -> list:
    """(log time [ns], publish time [ns], decoded message) of one topic, in log-time order;
    JSON messages as dicts."""
    with open(path / "run.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        if topic == "/solver":
            return [(m.log_time, m.publish_time, json.loads(m.data))
                    for _, _, m in reader.iter_messages(topics=[topic], log_time_order=True)]
        return [(m.log_time, m.publish_time, decoded)
                for _, _, m, decoded in reader.iter_decoded_messages(topics=[topic], log_time_order=True)]


def nanoseconds(seconds) -> list[int]:
    return [int(round(t * 1e9)) for t in seconds]


def test_channels_schemas_and_counts_match_the_run(swing):
    """One /rods and one /frames message per saved sample at its time; one /solver message per
    step (summary.json's count) plus the initial state; schemas named, not hashed; the
    statistics agree with the messages actually in the file."""
    summary = json.loads((swing / "summary.json").read_text())
    times = np.load(swing / "result.npz")["time"]
    with open(swing / "run.mcap", "rb") as fh:
        reader = make_reader(fh)
        info = reader.get_summary()
        topics = {c.topic: c for c in info.channels.values()}
        assert sorted(topics) == ["/frames", "/rods", "/solver"]  # no preview was rendered
        schema = {t: info.schemas[c.schema_id] for t, c in topics.items()}
        assert (schema["/rods"].name, schema["/rods"].encoding) == ("foxglove.SceneUpdate", "protobuf")
        assert (schema["/frames"].name, topics["/frames"].message_encoding) == ("foxglove.FrameTransforms",
                                                                                "protobuf")
        assert (schema["/solver"].name, schema["/solver"].encoding) == ("ropekit.SolverStep", "jsonschema")
        assert json.loads(schema["/solver"].data) == SOLVER_SCHEMA
        counts = {t: info.statistics.channel_message_counts[c.id] for t, c in topics.items()}
    assert counts == {"/rods": len(times), "/frames": len(times), "/solver": summary["steps"]["count"] + 1}
    for topic in ("/rods", "/frames"):
        logged = messages(swing, topic)
        assert [t for t, _, _ in logged] == nanoseconds(times)
        assert all(log == publish for log, publish, _ in logged)  # simulation time, no wall clock
    solver = messages(swing, "/solver")
    assert [t for t, _, _ in solver] == nanoseconds([0.0] + summary["steps"]["time"])
    log = read_run_log(swing)
    assert {t: c.messages for t, c in log.channels.items()} == counts
    assert log.channels["/rods"].end == nanoseconds([times[-1]])[0]


def test_rods_are_the_sampled_centerlines(swing):
    """Each /rods update holds one entity per rod, in the world frame at the sample's time,
    whose line strip is the rod sampled as a bake samples it (4 points per element), exactly
    (both are float64); no tube unless asked for."""
    trajectory = load_run(swing).trajectory
    [rod] = bake_rods(trajectory, BakeOptions(skin=False))
    for k, (t, _, update) in enumerate(messages(swing, "/rods")):
        [entity] = update.entities
        assert (entity.id, entity.frame_id) == ("rope", "world")
        assert entity.timestamp.ToNanoseconds() == t
        [line] = entity.lines
        points = np.array([[p.x, p.y, p.z] for p in line.points])
        np.testing.assert_array_equal(points, rod.samples.positions[k])
        assert len(entity.triangles) == 0


def quaternion_matrix(q) -> np.ndarray:
    """The rotation matrix (columns: the child frame's axes in the parent) of a unit quaternion."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_frames_place_the_rod_ends_and_probes(swing):
    """/frames gives world -> rope/start, rope/end and rope/probe0 (the probe at s = 0.2 m):
    translations are the positions, and the rotation's columns are the section frame i1, i2,
    i3 (Trajectory.sample), both to 1e-12 (the quaternion's round trip)."""
    trajectory = load_run(swing).trajectory
    for k, (_, _, update) in enumerate(messages(swing, "/frames")):
        names = [t.child_frame_id for t in update.transforms]
        assert names == ["rope/start", "rope/end", "rope/probe0"]
        fields = trajectory.sample("rope", [0.0, 0.5, 0.2], frame=k)
        for i, transform in enumerate(update.transforms):
            assert transform.parent_frame_id == "world"
            p = transform.translation
            np.testing.assert_allclose([p.x, p.y, p.z], fields.positions[i], rtol=0, atol=1e-12)
            np.testing.assert_allclose(quaternion_matrix(transform.rotation), fields.frames[i].T, atol=1e-12)


def test_solver_steps_are_the_run_statistics(swing):
    """/solver step k (k >= 1) carries summary.json's time, dt and iterations of step k, the
    residual before the first Newton iteration and after each (the last one the summary's
    residual), and, on steps that end on an output frame, the frame's energies as in result.npz."""
    summary = json.loads((swing / "summary.json").read_text())
    columns = summary["steps"]
    result = np.load(swing / "result.npz")
    solver = [m for _, _, m in messages(swing, "/solver")]
    assert solver[0]["step"] == 0 and solver[0]["energy"]["kinetic"] == 0.0  # released from rest
    for k, step in enumerate(solver[1:]):
        assert step["step"] == k + 1
        assert step["time"] == columns["time"][k] and step["dt"] == columns["dt"][k]
        assert step["iterations"] == columns["iterations"][k] == len(step["residuals"]) - 1
        assert step["residuals"][-1] == step["residual"] == columns["residual"][k]
        assert step["failed_steps"] >= 0 and step["reanchored"] >= 0
        assert "contact" not in step  # the swing has no contact
    with_energy = [s for s in solver if "energy" in s]
    assert [s["time"] for s in with_energy] == pytest.approx(result["time"].tolist(), abs=1e-12)
    for key in ("kinetic", "strain", "gravity", "driver_work"):
        assert [s["energy"][key] for s in with_energy] == result[f"energy/{key}"].tolist()


def test_metadata_holds_the_scene_the_version_and_the_command(swing):
    log = read_run_log(swing)
    meta = log.metadata["ropekit"]
    assert meta["version"] == ropekit.__version__
    assert meta["scene"] == (swing.parent / "scene.toml").read_text()
    assert meta["command_line"] == f"ropekit run {swing.parent / 'scene.toml'} -o {swing} -q"
    assert (meta["status"], meta["message"]) == ("completed", "")
    assert log.library.startswith("foxglove-sdk-python/")


def test_the_same_run_gives_the_same_bytes(tmp_path):
    """Nothing wall-clock goes into the file: the same scene and command line give the same
    bytes (the solve and the writer are deterministic)."""
    first = run(tmp_path, SWING) / "run.mcap"
    kept = tmp_path / "first.mcap"
    shutil.copy(first, kept)
    second = run(tmp_path, SWING) / "run.mcap"
    assert second.read_bytes() == kept.read_bytes()


def test_tubes_as_triangle_lists_when_asked(tmp_path):
    """With [output.log] tubes = true each entity also holds the tube as a triangle list: the
    bake's swept vertices (its samples and sides) and its triangle indices."""
    out = run(tmp_path, SWING + "\n[output.log]\ntubes = true\n\n[output.bake]\nsamples = 2\nsides = 6\n")
    trajectory = load_run(out).trajectory
    [rod] = bake_rods(trajectory, BakeOptions(samples=2, sides=6, skin=False))
    _, _, update = messages(out, "/rods")[-1]
    [triangles] = update.entities[0].triangles
    points, _ = sweep(rod.tube, rod.samples.positions[-1], rod.samples.frames[-1])
    np.testing.assert_array_equal(np.array([[p.x, p.y, p.z] for p in triangles.points]), points)
    np.testing.assert_array_equal(np.array(triangles.indices), rod.tube.triangles.ravel())
    assert len(update.entities[0].lines[0].points) == 4 * 2 + 1  # the centerline at the same samples


def test_static_run_log(tmp_path):
    """A static run logs its load steps at k / 24 s (as a bake places them): /solver gives each
    load step's factor, iterations and residuals; /rods and /frames one message per step."""
    out = run(tmp_path, STATIC)
    summary = json.loads((out / "summary.json").read_text())
    solver = messages(out, "/solver")
    assert [t for t, _, _ in solver] == nanoseconds([0.0, 1 / 24, 2 / 24])
    assert [m["load_factor"] for _, _, m in solver] == [0.0, 0.5, 1.0]
    assert [m["residuals"] for _, _, m in solver] == [s["residuals"] for s in summary["steps"]]
    assert len(messages(out, "/rods")) == len(messages(out, "/frames")) == 3
    [entity] = messages(out, "/rods")[-1][2].entities
    tip = entity.lines[0].points[-1]
    np.testing.assert_array_equal([tip.x, tip.y, tip.z], np.load(out / "result.npz")["beam/positions"][-1, -1])


def test_failed_run_is_logged_with_its_status(tmp_path):
    out = run(tmp_path, SWING.replace("fps = 50", "fps = 50\nmax_iterations = 1\ntolerance = 1e-14\ndt_min = 1e-3"))
    log = read_run_log(out)
    assert log.metadata["ropekit"]["status"] == "failed"
    assert "did not converge" in log.metadata["ropekit"]["message"]
    assert log.channels["/rods"].messages == 1 and log.channels["/solver"].messages == 1  # the initial state


def test_log_can_be_turned_off(tmp_path):
    assert not (run(tmp_path / "a", SWING, "--no-mcap") / "run.mcap").exists()
    assert not (run(tmp_path / "b", SWING + "mcap = false\n") / "run.mcap").exists()


def test_truncated_file_is_reported_not_crashed_on(swing, tmp_path, capsys):
    """A run log cut anywhere (copied halfway, a full disk) is one RunLogError saying so, and
    `ropekit log` turns it into one line and exit status 2; the whole file lists its channels."""
    data = (swing / "run.mcap").read_bytes()
    for cut in (0, 7, 40, len(data) // 3, len(data) // 2, len(data) - 9, len(data) - 1):
        broken = tmp_path / f"cut{cut}.mcap"
        broken.write_bytes(data[:cut])
        with pytest.raises(RunLogError, match=r"truncated|damaged"):
            read_run_log(broken)
        assert main(["log", str(broken)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"ropekit: error: {broken}: ")
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    with pytest.raises(RunLogError):
        read_run_log(garbage)
    with pytest.raises(RunLogError, match="no such file"):
        read_run_log(tmp_path / "missing.mcap")
    assert main(["log", str(swing)]) == 0
    out = capsys.readouterr().out
    assert "/rods: 6 messages (foxglove.SceneUpdate, protobuf, 0 .. 0.1 s)" in out


def test_a_trajectory_without_recorded_steps(tmp_path):
    """write_run_log from the Python API with no StepRecorder: the trajectory's own per-step
    statistics (time, dt, iterations, final residual) still make the /solver messages."""
    scene = scene_from_dict(tomllib.loads(SWING))
    trajectory = ropekit.solve_dynamic(scene.model, scene.analysis.settings)
    path = write_run_log(tmp_path / "api.mcap", trajectory, fps=50.0)
    assert path == tmp_path / "api.mcap"
    with open(path, "rb") as fh:
        steps = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/solver"])]
    assert len(steps) == len(trajectory.steps) + 1 and "residuals" not in steps[1]
    assert [s["iterations"] for s in steps[1:]] == [s["iterations"] for s in trajectory.steps]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["api.mcap"]  # no temporary file


DROP = """
[scene]
name = "drop"
gravity = [0, 0, -9.81]

[materials.rubber]
youngs_modulus = 5e6
poisson_ratio = 0.45
density = 1200

[rods.rope]
material = "rubber"
elements = 4
section = { shape = "circle", diameter = 0.01 }
centerline = { kind = "line", start = [0, 0, 0.0075], end = [0.2, 0, 0.0075], up = [0, 1, 0] }

[[colliders]]
kind = "plane"

[analysis]
kind = "dynamic"
duration = 0.1
fps = 20
integrator = "generalized_alpha"
rho_inf = 0.0
"""


def test_contact_of_every_frame_is_in_the_log(tmp_path):
    """A rope dropped 2.5 mm onto a floor: the /solver messages of the output frames carry the
    frame's contact pairs, smallest gap and contact force, equal to result.npz's contact series."""
    out = run(tmp_path, DROP)
    result = np.load(out / "result.npz")
    framed = [m for _, _, m in messages(out, "/solver") if "energy" in m]
    assert len(framed) == len(result["time"]) and all("contact" in m for m in framed)
    for key in ("pairs", "min_gap", "force"):
        logged = [np.inf if m["contact"][key] is None else m["contact"][key] for m in framed]
        assert logged == result[f"contact/{key}"].tolist()
    assert framed[-1]["contact"]["pairs"] > 0 and framed[-1]["contact"]["force"] > 0  # it landed
