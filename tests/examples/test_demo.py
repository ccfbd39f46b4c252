"""`ropekit demo --quick` (the demo scene cut to its first half second, at low resolution) writes
everything the full demo does: results, a USD stage that passes every usd-core validator, an MCAP
run log that reads back, and a preview whose frames show the rope and the sphere (that part is
skipped only where off-screen OpenGL does not work). The packaged scene is the shipped
assets/scenes/demo.toml."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from PIL import Image
from pxr import Usd, UsdGeom, UsdSkel, UsdValidation

from ropekit.cli import main
from ropekit.demo import QUICK, demo_scene, demo_source
from ropekit.preview.gl import probe

ROOT = Path(__file__).resolve().parents[2]
FRAMES = round(QUICK["analysis"]["duration"] * QUICK["analysis"]["fps"]) + 1


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> tuple[Path, str]:
    """The quick demo's output folder and what it printed."""
    out = tmp_path_factory.mktemp("demo") / "out"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(io.StringIO()):
        assert main(["demo", "--quick", "-o", str(out)]) == 0
    return out, printed.getvalue()


def test_the_packaged_scene_is_the_shipped_one():
    assert demo_source().read_text(encoding="utf-8") == (ROOT / "assets/scenes/demo.toml").read_text(encoding="utf-8")


def test_demo_writes_its_outputs(demo):
    out, printed = demo
    for name in ("result.npz", "summary.json", "scene.json", "run.mcap", "demo.usdc", "demo_stripes.png"):
        assert (out / name).is_file(), name
        assert f"{out}/{name}" in printed or name in ("scene.json", "demo_stripes.png"), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["frames"] == FRAMES
    with np.load(out / "result.npz") as result:
        positions = result["rope/positions"]
    assert np.all(np.isfinite(positions))
    handle = next(p for p in summary["probes"] if p["at"] == "start")
    motion = demo_scene(quick=True, preview=False).model.constraints[0].motion
    np.testing.assert_allclose(handle["position"], motion.position(summary["time"], None), atol=1e-9)
    assert positions[:, :, 2].min() > 0.0  # above the ground


def test_demo_stage_validates(demo):
    out, _ = demo
    stage = Usd.Stage.Open(str(out / "demo.usdc"))
    context = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    assert [f"{e.GetName()}: {e.GetMessage()}" for e in context.Validate(stage)] == []
    prims = list(stage.Traverse())
    curves = [p for p in prims if p.IsA(UsdGeom.BasisCurves)]
    skinned = [p for p in prims if p.IsA(UsdGeom.Mesh) and p.HasAPI(UsdSkel.BindingAPI)]
    colliders = sorted(p.GetName() for p in prims if p.IsA(UsdGeom.Mesh) and "/colliders/" in str(p.GetPath()))
    assert len(curves) == 1 and len(skinned) == 1
    assert colliders == ["plane_0", "sphere_1"]
    points = UsdGeom.BasisCurves(curves[0]).GetPointsAttr()
    assert len(points.GetTimeSamples()) == FRAMES


def test_demo_run_log_reads_back(demo):
    out, _ = demo
    with open(out / "run.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = {c.topic: summary.statistics.channel_message_counts[c.id] for c in summary.channels.values()}
        rods = [decoded for *_, decoded in reader.iter_decoded_messages(topics=["/rods"])]
    assert topics["/rods"] == topics["/frames"] == FRAMES
    assert topics["/solver"] > 0
    assert len(rods) == FRAMES and all(len(r.entities) > 0 for r in rods)


def test_demo_preview_shows_the_rope(demo):
    reason = probe()
    if reason is not None:
        pytest.skip(f"no off-screen OpenGL on this machine: {reason}")
    out, printed = demo
    frames = sorted((out / "preview").glob("frame_*.png"))
    assert len(frames) == FRAMES
    assert (out / "preview" / "preview.mp4").stat().st_size > 0 and "preview.mp4" in printed
    size = (QUICK["output.render"]["width"], QUICK["output.render"]["height"])
    for path in frames:
        image = np.asarray(Image.open(path).convert("RGB"), dtype=int)
        assert image.shape == (size[1], size[0], 3)
        background = np.all(image == 255, axis=2)
        assert 0.01 < 1 - background.mean() < 0.9, path.name  # not blank: grid, sphere and rope
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        assert np.count_nonzero((r > g + 30) & (g > b + 10)) > 5, path.name  # the rope's orange-brown


def test_demo_bad_input_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--fast"])
    assert exc.value.code == 2
    capsys.readouterr()
    (tmp_path / "file").write_text("")
    assert main(["demo", "--quick", "-o", str(tmp_path / "file")]) == 2
    err = capsys.readouterr().err
    assert err == f"ropekit: error: {tmp_path / 'file'}: exists and is not a folder; give -o a folder\n"
