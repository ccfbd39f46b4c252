"""Off-screen rendering, checked on the pixels: where the rope projects the image is not the
background, where nothing is it is exactly the background, a swinging rope moves, the stripe
winds with the twist, field colours and the colour bar, turntables, colliders, movies and the
preview folder, `ropekit preview` and `ropekit run` with `preview = true`.

The first render runs in a child process (VTK without any OpenGL kills its process instead of
raising): where it fails, every test here is skipped with its reason. Images are small (160 x
120) so the whole file renders in a few seconds on a software rasterizer.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from scene_texts import swing_toml

import ropekit as rk
from ropekit.bake.texture import png_bytes
from ropekit.cli import main
from ropekit.errors import PreviewError
from ropekit.preview import PreviewOptions, render_frames, write_preview
from ropekit.preview.framing import bounds, project
from ropekit.preview.geometry import ground_grid
from ropekit.preview.gl import probe, try_render
from ropekit.preview.render import COLLIDER_COLOR

ROOT = Path(__file__).resolve().parents[2]
W, H = 160, 120
WHITE = np.array([255, 255, 255])

SWING = swing_toml('preview = true\n\n[output.render]\nwidth = 160\nheight = 120', diameter=0.03,
                   duration=0.3, fps=10, analysis='dt = 0.005')


@pytest.fixture(scope="module", autouse=True)
def gl():
    reason = probe()
    if reason is not None:
        pytest.skip(f"no off-screen OpenGL on this machine: {reason}")


@pytest.fixture(scope="module")
def swing(tmp_path_factory) -> Path:
    """A released rope swinging down (4 frames, 0.1 s apart) run with its preview and run log."""
    folder = tmp_path_factory.mktemp("swing")
    (folder / "swing.toml").write_text(SWING)
    assert main(["run", str(folder / "swing.toml"), "-o", str(folder / "out"), "-q"]) == 0
    return folder / "out"


def rope(twist_turns: float = 0.0, stretch: float = 0.0, diameter: float = 0.08, dynamic: bool = False,
         frames: int = 1) -> rk.Trajectory:
    """A straight rope along x from 0 to 1 m (i2 = y, i3 = z at rest), with an axial strain
    growing linearly from 0 to `stretch` along it, twisted by `twist_turns` full turns in its
    last frame (k / frames of them in frame k - 1). No solve."""
    mat = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
    rod = rk.Rod("rope", rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1]), rk.circle(diameter), mat, 8)
    s = rod.node_s
    q = np.zeros((frames, rod.node_count, 7))
    q[..., 0] = 0.5 * stretch * s**2  # u' = stretch * s: e grows along the rope
    q[..., 3] = stretch * s
    q[..., 6] = 2 * math.pi * twist_turns * s * np.arange(1, frames + 1)[:, None] / frames  # growing over time
    q = q.reshape(frames, -1)
    qdot = np.zeros_like(q) if dynamic else None
    return rk.Trajectory(rk.Model([rod]), np.arange(frames) / 10.0, q, qdot=qdot)


def still(trajectory, **options):
    options = {"width": W, "height": H, "grid": False, "mode": "still", **options}
    return next(render_frames(trajectory, PreviewOptions(**options)))


def centerline_pixels(frame, trajectory, count: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Projected centerline points (count, 2) of the frame's sample and the tube's radius there
    in pixels (count,)."""
    rod = trajectory.model.rods[0]
    fields = trajectory.sample(rod.name, np.linspace(0.0, rod.length, count), frame=frame.sample)
    pixels = project(frame.camera, fields.positions, W, H)
    depth = (fields.positions - frame.camera.position) @ frame.camera.basis()[2]
    scale = (H / 2) / math.tan(math.radians(frame.camera.view_angle) / 2)
    return pixels, rod.section.radius * scale / depth


def background_mask(image: np.ndarray, background=WHITE) -> np.ndarray:
    return np.all(image == background, axis=-1)


def distance_to(points: np.ndarray) -> np.ndarray:
    """Distance (H, W) in pixels from each pixel centre to the nearest of `points` (k, 2)."""
    rows, cols = np.mgrid[0:H, 0:W]
    centres = np.stack([cols + 0.5, rows + 0.5], axis=-1).reshape(-1, 2)
    return cKDTree(points).query(centres)[0].reshape(H, W)


def test_rope_covers_its_projection_and_nothing_else():
    """Every pixel on the projected centerline shows the rope (at least 60 levels off the white
    background: the tube is orange, about 200/140/75); every pixel farther than the projected
    radius plus 2 pixels (anti-aliasing reaches about one) is exactly the background. So the
    renderer places the rope where the camera model says, and draws nothing else."""
    trajectory = rope()
    frame = still(trajectory, stripes=False)
    image = frame.image.astype(int)
    assert image.shape == (H, W, 3) and image.max() == 255 and image.min() < 200  # not blank, not all black
    pixels, radius = centerline_pixels(frame, trajectory)
    cols, rows = np.floor(pixels).astype(int).T
    inside = (cols >= 0) & (cols < W) & (rows >= 0) & (rows < H)
    assert inside.all()  # framed: the whole rope is in the image
    assert np.all(np.max(np.abs(image[rows, cols] - WHITE), axis=-1) >= 60)
    far = distance_to(pixels) > radius.max() + 2.0
    assert far.mean() > 0.5  # most of the image is away from the rope
    assert np.all(background_mask(frame.image)[far])
    colour = image[~background_mask(frame.image)].mean(axis=0)
    assert colour[0] > colour[1] > colour[2]  # lit orange, the options' colour (0.80, 0.55, 0.30)


def test_background_and_grid():
    """A background colour is used where nothing is (the image corners, above the rope), and
    the ground grid puts lines below the rope that a render without it does not have."""
    trajectory = rope()
    grey = (0.2, 0.3, 0.4)
    frame = still(trajectory, background=grey)
    expected = np.round(255 * np.array(grey))
    assert np.all(frame.image[0, 0] == expected) and np.all(frame.image[0, -1] == expected)
    gridded = still(trajectory, grid=True)
    # a line changes the pixels under it by tens of levels; the supersampling filter leaves a
    # fringe of a few levels around lines, which is not what this checks
    changed = np.max(np.abs(gridded.image.astype(int) - still(trajectory).image), axis=-1) > 16
    assert changed.sum() > 200
    # the lines lie where ground_grid puts them: within 2 pixels of its projected segments
    radius = trajectory.model.rods[0].section.radius
    box = bounds(trajectory.sample("rope", np.linspace(0, 1, 9)).positions, radius)
    points, segments = ground_grid(box.lower, box.upper, (0, 0, 1), gap=0.05 * np.max(box.upper - box.lower))
    t = np.linspace(0.0, 1.0, 400)[:, None, None]
    along = (1 - t) * points[segments[:, 0]] + t * points[segments[:, 1]]
    _, _, forward = gridded.camera.basis()
    along = along.reshape(-1, 3)[(along.reshape(-1, 3) - gridded.camera.position) @ forward > 0.01]
    assert np.all(distance_to(project(gridded.camera, along, W, H))[changed] < 2.0)


def test_swinging_rope_moves_and_stays_in_frame(swing):
    """Frame 3 of the released rope differs from frame 0 where the rope moved: the pixels it
    covers in frame 3 are mostly background in frame 0. No frame touches the image border
    (the framing holds the whole run)."""
    from ropekit.result import load_run

    run = load_run(swing)
    frames = list(render_frames(run.trajectory, PreviewOptions(width=W, height=H, grid=False), run_fps=10.0))
    assert [f.sample for f in frames] == [0, 1, 2, 3]
    first, last = (~background_mask(f.image) for f in (frames[0], frames[-1]))
    assert last.sum() > 100 and first.sum() > 100
    moved = last & ~first
    assert moved.sum() > 0.6 * last.sum()
    for frame in frames:
        rope_pixels = ~background_mask(frame.image)
        assert not (rope_pixels[0].any() or rope_pixels[-1].any() or rope_pixels[:, 0].any()
                    or rope_pixels[:, -1].any())
        assert frame.camera == frames[0].camera  # one camera for the whole animation


def test_same_scene_same_png_bytes():
    """Two renders of the same result (each with its own plotter) give the same PNG bytes."""
    trajectory = rope(twist_turns=1.0)
    a = png_bytes(still(trajectory, color_by="twist").image)
    b = png_bytes(still(trajectory, color_by="twist").image)
    assert a == b


def dark_columns(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every image column: whether it holds stripe pixels (darker than 45 % of the rope's
    median brightness, far below what the lighting alone gives), and their mean row."""
    brightness = image.astype(float).sum(axis=-1)
    rope_pixels = ~background_mask(image)
    dark = rope_pixels & (brightness < 0.45 * np.median(brightness[rope_pixels]))
    rows = np.arange(H)[:, None]
    count = dark.sum(axis=0)
    mean_row = np.where(count > 0, (dark * rows).sum(axis=0) / np.maximum(count, 1), np.nan)
    return count > 0, mean_row


def test_stripe_runs_straight_on_an_untwisted_rope_and_winds_on_a_twisted_one():
    """The stripe sits between -i2 and -(i2 + i3) (bake/texture.py), here facing -y. Seen from
    -y an untwisted rope shows it in every column through the rope at one height; seen from +y
    not at all (so shading alone makes no 'stripe' pixels); with three turns of twist it comes
    and goes along the rope and changes height, and without stripes it is gone."""
    front, back = dict(camera_direction=(0.0, -1.0, 0.0)), dict(camera_direction=(0.0, 1.0, 0.0))
    straight = still(rope(), **front).image
    through = np.any(~background_mask(straight), axis=0)
    has, row = dark_columns(straight)
    inner = np.nonzero(through)[0][3:-3]  # columns well inside the rope (not its rounded ends)
    assert has[inner].all() and np.nanstd(row[inner]) < 1.0
    assert not dark_columns(still(rope(), **back).image)[0].any()
    twisted = still(rope(twist_turns=3.0), **front).image
    has, row = dark_columns(twisted)
    assert 0.2 < has[inner].mean() < 0.9
    assert np.nanmax(row[inner]) - np.nanmin(row[inner]) > 2.0
    assert not dark_columns(still(rope(twist_turns=3.0), stripes=False, **front).image)[0].any()


def test_colour_by_strain_with_a_colour_bar():
    """Axial strain growing from 0 at the pinned end to 4 % at the free end, on the diverging
    map centred on zero: near s = 0 the tube is grey (red and blue within 40 levels), near
    s = L red (red 60 levels above blue); the colour bar spans blue to red under the rope."""
    trajectory = rope(stretch=0.04)
    frame = still(trajectory, color_by="strain", stripes=False, camera_direction=(0.0, -1.0, 0.2))
    image = frame.image.astype(int)
    pixels, _ = centerline_pixels(frame, trajectory)
    (c0, r0), (c1, r1) = np.floor(pixels[3]).astype(int), np.floor(pixels[-4]).astype(int)
    start, end = image[r0, c0], image[r1, c1]
    assert abs(start[0] - start[2]) < 40
    assert end[0] - end[2] > 60
    bar = image[int(0.85 * H):]  # the bottom of the image: the colour bar
    assert np.any(bar[..., 2] - bar[..., 0] > 80) and np.any(bar[..., 0] - bar[..., 2] > 80)
    assert pixels[:, 1].max() < 0.8 * H  # the framing leaves the bar's room free


def test_turntable_of_a_static_result():
    """A static result turned round once in 4 frames: every frame shows the rope, the frames
    differ, and the camera keeps its distance."""
    trajectory = rope(twist_turns=1.0)
    frames = list(render_frames(trajectory, PreviewOptions(width=W, height=H, mode="turntable", fps=4.0,
                                                           turntable_seconds=1.0)))
    assert len(frames) == 4 and {f.sample for f in frames} == {0}
    assert frames[1].time == pytest.approx(0.25)  # frame k at k / fps
    distances = [np.linalg.norm(f.camera.position - f.camera.focal_point) for f in frames]
    np.testing.assert_allclose(distances, distances[0], rtol=1e-12)
    for a, b in zip(frames, frames[1:]):
        assert np.any(a.image != b.image)
    for f in frames:
        assert (~background_mask(f.image)).sum() > 50


def test_collider_hook_draws_a_static_mesh():
    """A collider (any mesh with vertices and faces) below the rope is drawn grey where it
    projects; the framing stays on the rods."""
    import trimesh

    trajectory = rope()
    floor = trimesh.creation.box(extents=(1.2, 0.6, 0.02), transform=trimesh.transformations.translation_matrix(
        (0.5, 0.0, -0.2)))
    frames = render_frames(trajectory, PreviewOptions(width=W, height=H, grid=False, mode="still"),
                           colliders={"floor": floor})
    frame = next(frames)
    col, row = np.floor(project(frame.camera, np.array([0.5, 0.0, -0.19]), W, H)).astype(int)
    pixel = frame.image[row, col].astype(int)
    assert not np.all(pixel == 255)
    grey = np.array(COLLIDER_COLOR)
    assert np.ptp(pixel) < 0.15 * 255 * (1 + np.ptp(grey))  # a grey, not the rope's orange
    np.testing.assert_array_equal(frame.camera.position, still(trajectory).camera.position)


def test_preview_folder_frames_and_movies(tmp_path):
    """write_preview writes frame_NNNN.png (the rendered images, bytes for bytes) and a movie
    with one frame per image; a second preview replaces the first whole (no stale frames); a
    folder holding other files is refused before anything is written."""
    import imageio.v2 as imageio
    import imageio.v3 as iio

    trajectory = rope(twist_turns=1.0, dynamic=True, frames=4)
    target = tmp_path / "preview"
    done = write_preview(trajectory, target, PreviewOptions(width=W, height=H), run_fps=10.0, keep_images=True)
    assert [p.name for p in done.frames] == [f"frame_{k:04d}.png" for k in range(4)]
    assert done.movie == target / "preview.mp4"
    assert sorted(p.name for p in target.iterdir()) == [p.name for p in done.frames] + ["preview.mp4"]
    assert [data for _, data in done.images] == [p.read_bytes() for p in done.frames]
    np.testing.assert_allclose([t for t, _ in done.images], [0.0, 0.1, 0.2, 0.3])
    assert iio.imread(done.frames[2]).shape == (H, W, 3)
    reader = imageio.get_reader(done.movie)
    assert reader.count_frames() == 4 and reader.get_data(0).shape == (H, W, 3)
    reader.close()

    again = write_preview(trajectory, target, PreviewOptions(width=W, height=H, fps=5.0, movie="gif"),
                          run_fps=10.0)
    assert sorted(p.name for p in target.iterdir()) == ["frame_0000.png", "frame_0001.png", "preview.gif"]
    assert iio.imread(again.movie, index=None).shape == (2, H, W, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["preview"]  # no temporary folders left

    other = tmp_path / "work"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    with pytest.raises(PreviewError, match="holds files that are not preview frames"):
        write_preview(trajectory, other, PreviewOptions(width=W, height=H))
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
    with pytest.raises(PreviewError, match="frame 9 is out of range"):
        write_preview(trajectory, tmp_path / "new", PreviewOptions(mode="still", frame=9))
    assert not (tmp_path / "new").exists()


def test_run_with_preview_puts_its_frames_into_the_log(swing):
    """`ropekit run` with preview = true renders DIR/preview at the run's fps and logs the
    same PNG bytes on /preview at the frames' simulation times."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    frames = sorted((swing / "preview").glob("frame_*.png"))
    assert len(frames) == 4 and (swing / "preview" / "preview.mp4").is_file()
    with open(swing / "run.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        images = [(m.log_time, decoded) for _, _, m, decoded in reader.iter_decoded_messages(topics=["/preview"])]
    assert [t for t, _ in images] == [0, 100_000_000, 200_000_000, 300_000_000]
    assert [img.data for _, img in images] == [p.read_bytes() for p in frames]
    assert {img.format for _, img in images} == {"png"}


def test_cli_preview_and_its_errors(swing, tmp_path, capsys):
    out = tmp_path / "look"
    assert main(["preview", str(swing), "-o", str(out), "--width", "96", "--height", "64", "--fps", "5",
                 "--movie", "gif", "--color-by", "moment", "--camera", "0.3,-1.5,0.2", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["frame_0000.png", "frame_0001.png", "preview.gif"]
    capsys.readouterr()
    for args, fragment in [
        (["--color-range", "1,0"], "color_range must be two increasing numbers"),
        (["--width", "95"], "an mp4 needs an even width and height, got 95x120"),
        (["--mode", "still", "--frame", "7"], "frame 7 is out of range"),
        (["--direction", "0,0,1"], "looks along view_up"),
    ]:
        assert main(["preview", str(swing), "-o", str(tmp_path / "bad"), *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and fragment in err[0], err
        assert not (tmp_path / "bad").exists()
    assert main(["preview", str(tmp_path / "missing")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_no_opengl_is_one_line_not_a_crash(swing, tmp_path):
    """With EGL broken (no vendor library) VTK's first render kills its process with SIGSEGV;
    the probe sees that in its child and `ropekit preview` stops with one line and status 1."""
    env = {**os.environ, "__EGL_VENDOR_LIBRARY_FILENAMES": str(tmp_path / "none.json"),
           "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}
    reason = try_render(env)
    if reason is None:  # an EGL that does not go through libglvnd's vendor files
        pytest.skip("could not break EGL here by hiding its vendor library")
    assert "crashed" in reason and "libegl1" in reason
    proc = subprocess.run([sys.executable, "-m", "ropekit", "preview", str(swing), "-o", str(tmp_path / "p")],
                          env={**env, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ropekit: error: cannot render a preview on this machine")
    assert not (tmp_path / "p").exists()


def test_a_groom_is_drawn_as_lines_on_its_head():
    """A groom's strands, far thinner than a pixel, are drawn as hair-coloured lines on their
    skin-coloured root surface: both colours are in the image, hair where strands project beyond
    the head's outline."""
    from ropekit.model.colliders import Sphere
    from ropekit.model.groom import Generate, Groom, RootSurface, generate, groom_rods
    from ropekit.preview.render import HAIR_COLOR, SKIN_COLOR

    vertices, faces = Sphere(center=[0, 0, 0], radius=0.1).surface(1.0)
    surface = RootSurface(vertices, faces)
    strands = generate(surface, Generate(30, 0.08, seed=1), points_per_strand=9)
    rods, clamps, widths = groom_rods("hair", strands, 1e-4, surface, 2)
    model = rk.Model(rods, clamps, grooms=(Groom("hair", tuple(r.name for r in rods), widths, surface),))
    result = rk.solve_static(model, rk.StaticSettings(load_steps=1))
    frame = next(iter(render_frames(result, PreviewOptions(width=W, height=H, grid=False, anti_aliasing=False))))
    image = frame.image.astype(float)

    def near(color, tolerance=60.0):
        return np.linalg.norm(image - 255 * np.asarray(color), axis=2) < tolerance

    hair, skin = near(HAIR_COLOR), near(SKIN_COLOR, 90.0)
    assert skin.sum() > 200 and hair.sum() > 30
    rows, cols = np.nonzero(skin)
    outside = hair.copy()
    outside[rows.min():rows.max() + 1, cols.min():cols.max() + 1] = False
    assert outside.sum() > 10  # strands stick out of the head
