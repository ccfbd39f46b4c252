"""Preview planning without rendering: options, the frame timeline, camera framing and the
projection the pixel tests rely on, the ground grid. Nothing here needs OpenGL."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from ropekit.errors import PreviewError, SceneError
from ropekit.preview import PreviewOptions
from ropekit.preview.framing import Bounds, bounds, frame_box, placed, project, turntable
from ropekit.preview.geometry import field_range, field_values, ground_grid, nice_step, rod_geometry
from ropekit.preview.outputs import cameras
from ropekit.preview.timeline import timeline
from ropekit.scene import scene_from_dict
from ropekit.trajectory import Trajectory

from bake_states import straight_state_trajectory


def dynamic(trajectory: Trajectory, fps: float) -> Trajectory:
    """The same states as a dynamic result sampled at `fps` (rates make it dynamic)."""
    count = len(trajectory)
    return Trajectory(trajectory.model, np.arange(count) / fps, trajectory.q, qdot=np.zeros_like(trajectory.q))


@pytest.mark.parametrize("changes, fragment", [
    ({"width": 8}, "width must be an integer in [16, 8192], got 8"),
    ({"height": 480.0}, "height must be an integer"),
    ({"width": 641}, "an mp4 needs an even width and height, got 641x480"),
    ({"movie": "avi"}, "movie must be one of 'mp4', 'gif', 'none', got 'avi'"),
    ({"mode": "orbit"}, "mode must be one of"),
    ({"color_by": "stress"}, "color_by must be one of 'none', 'strain', 'twist', 'moment'"),
    ({"fps": 0}, "fps must be a positive number, got 0"),
    ({"fps": math.nan}, "fps must be a positive number"),
    ({"background": (1, 1)}, "background must be three numbers in [0, 1]"),
    ({"color": (0.5, 2.0, 0.5)}, "color must be three numbers in [0, 1]"),
    ({"camera_direction": (0, 0, 0)}, "camera_direction must be a non-zero vector"),
    ({"camera_position": (1, "a", 0)}, "camera_position must be three numbers"),
    ({"color_range": (1.0, 1.0)}, "color_range must be two increasing numbers"),
    ({"grid": 1}, "grid must be true or false, got 1"),
    ({"frame": 1.5}, "frame must be an integer, got 1.5"),
])
def test_bad_options_say_which_and_why(changes, fragment):
    with pytest.raises(PreviewError) as info:
        PreviewOptions().with_changes(**changes)
    assert fragment in str(info.value)
    assert isinstance(info.value, ValueError)  # bad input: the CLI's exit status 2


def test_unknown_option_is_named():
    with pytest.raises(PreviewError, match="unknown preview option 'colour'"):
        PreviewOptions().with_changes(colour=(1, 0, 0))


def test_gif_may_have_odd_sizes_and_none_changes_nothing():
    options = PreviewOptions(movie="gif", width=161, height=121)
    assert options.with_changes(width=None, movie=None) == options


def test_timeline_at_the_run_fps_shows_every_sample_once():
    """A dynamic result at 50 fps previewed at 50 fps: frame k is sample k at t = k / 50 s."""
    trajectory = dynamic(straight_state_trajectory(frames=6), 50.0)
    plan = timeline(trajectory, PreviewOptions(), run_fps=50.0)
    assert plan.mode == "animation" and plan.fps == 50.0
    np.testing.assert_array_equal(plan.samples, np.arange(6))
    np.testing.assert_allclose(plan.times, np.arange(6) / 50.0, rtol=0, atol=1e-12)


def test_timeline_at_another_fps_takes_the_nearest_sample():
    """Half the rate keeps every other sample; double the rate shows each sample twice (the
    in-between times are half-way, and ties go to the earlier sample)."""
    trajectory = dynamic(straight_state_trajectory(frames=5), 10.0)  # t = 0 .. 0.4 s
    slow = timeline(trajectory, PreviewOptions(fps=5.0), run_fps=10.0)
    np.testing.assert_array_equal(slow.samples, [0, 2, 4])
    fast = timeline(trajectory, PreviewOptions(fps=20.0), run_fps=10.0)
    np.testing.assert_array_equal(fast.samples, [0, 0, 1, 1, 2, 2, 3, 3, 4])
    np.testing.assert_allclose(fast.times, np.arange(9) / 20.0, atol=1e-12)


def test_timeline_of_a_static_result_is_a_still_of_the_last_step_unless_asked():
    trajectory = straight_state_trajectory(frames=4)  # no rates: a static result (load steps)
    still = timeline(trajectory, PreviewOptions())
    assert still.mode == "still" and list(still.samples) == [3]
    steps = timeline(trajectory, PreviewOptions(mode="animation"))
    assert list(steps.samples) == [0, 1, 2, 3] and steps.fps == 24.0  # load step k at k / 24 s, as a bake
    turn = timeline(trajectory, PreviewOptions(mode="turntable", frame=1, fps=10, turntable_seconds=2.0))
    assert list(turn.samples) == [1] * 20
    with pytest.raises(PreviewError, match=r"frame 4 is out of range: the result has 4 time samples \(0 .. 3\)"):
        timeline(trajectory, PreviewOptions(mode="still", frame=4))


def corner_pixels(camera, box, width, height):
    return project(camera, box.corners, width, height)


@pytest.mark.parametrize("direction", [(0.4, -1.0, 0.35), (0.0, -1.0, 0.0), (1.0, 0.2, -0.6), (0.0, 0.1, 1.0)])
@pytest.mark.parametrize("size", [(640, 480), (200, 400)])
def test_framing_holds_the_box_inside_the_image_and_touches_the_margin(direction, size):
    """Every corner of the box projects inside the image, and the tightest corner sits at the
    margin (8 % of the half-size) to round-off: the camera is as close as it can be."""
    width, height = size
    box = Bounds(np.array([-0.1, -0.3, -1.0]), np.array([1.2, 0.2, 0.05]))
    camera = frame_box(box, direction, (0, 0, 1), width / height)
    pixels = corner_pixels(camera, box, width, height)
    offset = np.abs(pixels - [width / 2, height / 2]) / [width / 2, height / 2]  # 0 centre, 1 edge
    assert np.all(offset <= 0.92 + 1e-9)
    assert offset.max() == pytest.approx(0.92, abs=1e-6)


def test_turntable_keeps_the_box_in_view_at_every_angle():
    box = Bounds(np.array([0.0, -0.1, -0.5]), np.array([1.0, 0.1, 0.0]))
    views = turntable(box, (1.0, -1.0, 0.5), (0, 0, 1), 4 / 3, 12)
    distances = [np.linalg.norm(c.position - box.center) for c in views]
    np.testing.assert_allclose(distances, distances[0], rtol=1e-12)
    for camera in views:
        pixels = corner_pixels(camera, box, 640, 480)
        assert np.all((pixels >= 0) & (pixels <= [640, 480]))
        assert camera.view_up @ (camera.focal_point - camera.position) == pytest.approx(0.0, abs=1e-9)
    # the camera goes once round: the first view comes back after twelve steps of 30 degrees
    step = views[1].position - box.center, views[0].position - box.center
    horizontal = [v - (v @ [0, 0, 1]) * np.array([0, 0, 1]) for v in step]
    cos = horizontal[0] @ horizontal[1] / np.linalg.norm(horizontal[0]) / np.linalg.norm(horizontal[1])
    assert math.degrees(math.acos(cos)) == pytest.approx(30.0, abs=1e-9)


def test_explicit_camera_and_look_at_are_kept():
    box = Bounds(np.zeros(3), np.ones(3))
    options = PreviewOptions(camera_position=(3.0, -4.0, 2.0), look_at=(0.5, 0.5, 0.0))
    [camera] = cameras(options, box, 1, "still")
    np.testing.assert_array_equal(camera.position, [3.0, -4.0, 2.0])
    np.testing.assert_array_equal(camera.focal_point, [0.5, 0.5, 0.0])
    with pytest.raises(PreviewError, match="looks along view_up"):
        frame_box(box, (0, 0, 1), (0, 0, 1), 1.0)
    with pytest.raises(PreviewError, match="coincides"):
        placed((1, 1, 1), (1, 1, 1), (0, 0, 1))


def test_project_puts_the_focal_point_at_the_centre_and_up_at_the_top():
    camera = placed((0.0, -5.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 1))
    centre, above, right = project(camera, np.array([[0, 0, 0], [0, 0, 0.5], [0.5, 0, 0]]), 640, 480)
    np.testing.assert_allclose(centre, [320, 240])
    assert above[1] < 240 and above[0] == pytest.approx(320)  # rows count down from the top
    assert right[0] > 320 and right[1] == pytest.approx(240)
    # the vertical view angle: a point at tan(15 deg) * distance above the centre is on the top edge
    edge = project(camera, np.array([0.0, 0.0, 5.0 * math.tan(math.radians(15.0))]), 640, 480)
    assert edge[1] == pytest.approx(0.0, abs=1e-9)


def test_bounds_pad_by_the_radius_and_reject_nothing_finite():
    box = bounds(np.array([[[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]]), pad=0.5)
    np.testing.assert_array_equal(box.lower, [-0.5, -0.5, -0.5])
    np.testing.assert_array_equal(box.upper, [1.5, 2.5, 3.5])
    with pytest.raises(PreviewError, match="no finite rod positions"):
        bounds(np.array([[np.nan, 0.0, 0.0]]))


def test_grid_lies_under_the_box_with_round_spacing():
    lower, upper = np.array([0.0, -0.2, -1.0]), np.array([1.0, 0.2, 0.0])
    points, segments = ground_grid(lower, upper, (0, 0, 1), gap=0.05)
    np.testing.assert_allclose(points[:, 2], -1.05)  # the gap below the lowest point, normal to up
    assert segments.shape[1] == 2 and segments.max() < len(points)
    xs = np.unique(np.round(points[:, 0], 9))
    spacing = np.diff(xs)
    np.testing.assert_allclose(spacing, spacing[0])  # evenly spaced lines
    assert spacing[0] == pytest.approx(nice_step(2.0), rel=1e-12)  # twice the box size over about ten lines
    assert points[:, 0].min() < lower[0] and points[:, 0].max() > upper[0]  # reaching past the rods


@pytest.mark.parametrize("span, step", [(1.0, 0.1), (2.0, 0.2), (3.0, 0.5), (7.0, 1.0), (0.04, 0.005)])
def test_nice_step(span, step):
    assert nice_step(span) == pytest.approx(step)


def test_field_values_and_ranges():
    """The colour fields are read from the sampled strains and moments: e, rho1 - k1 and
    |(M2, M3)|; signed fields get a range symmetric about zero, the magnitude one from zero."""
    trajectory = straight_state_trajectory(frames=3)
    [rod] = rod_geometry(trajectory, [0, 1, 2])
    strains, moments = rod.samples.strains, rod.samples.moments
    np.testing.assert_array_equal(field_values(strains, moments, "twist"), strains[..., 1])
    np.testing.assert_allclose(field_values(strains, moments, "moment"), np.linalg.norm(moments[..., 1:], axis=-1))
    low, high = field_range([rod], "twist")
    assert low == -high and high == pytest.approx(np.abs(strains[..., 1]).max())
    assert field_range([rod], "moment")[0] == 0.0
    [still] = rod_geometry(trajectory, [0])  # at rest: no twist, and still a usable range
    assert field_range([still], "twist") == (-1.0, 1.0)


SCENE = """\
[materials.steel]
youngs_modulus = 200e9
poisson_ratio = 0.3
density = 7850

[rods.beam]
material = "steel"
elements = 2
section = { shape = "circle", diameter = 0.01 }
centerline = { kind = "line", start = [0, 0, 0], end = [1, 0, 0] }
"""


def load(extra: str):
    return scene_from_dict(tomllib.loads(SCENE + extra), source="scene.toml")


def test_scene_keys_for_the_preview_and_the_log():
    """[output] preview / mcap and the [output.render] and [output.log] tables become the
    scene's options; by default a run is logged without tubes and not previewed, and the log's
    tubes follow `usd`."""
    plain = load("")
    assert (plain.output.mcap, plain.output.mcap_tubes, plain.output.preview) == (True, False, False)
    assert plain.output.render == PreviewOptions()
    scene = load('[output]\npreview = true\nmcap = false\nusd = true\n[output.render]\nwidth = 320\nheight = 240\n'
                 'color_by = "twist"\ncamera_position = [1, 2, 3]\nbackground = [0, 0, 0]\n')
    assert (scene.output.mcap, scene.output.mcap_tubes, scene.output.preview) == (False, True, True)
    assert scene.output.render == PreviewOptions(width=320, height=240, color_by="twist",
                                                 camera_position=(1.0, 2.0, 3.0), background=(0.0, 0.0, 0.0))
    assert load("[output]\nusd = true\n[output.log]\ntubes = false\n").output.mcap_tubes is False


@pytest.mark.parametrize("extra, message", [
    ("[output.render]\nwidth = 641\n", "scene.toml: output.render: an mp4 needs an even width and height, got 641x480"),
    ("[output.render]\ncolour = [1, 0, 0]\n",
     "scene.toml: output.render: unknown key 'colour' (did you mean 'color'?)"),
    ("[output.render]\ncolor_by = \"stress\"\n", "scene.toml: output.render.color_by: unknown color_by 'stress'"),
    ("[output.render]\ncolor_range = [2, 1]\n", "scene.toml: output.render.color_range[1]: must be increasing"),
    ("[output.render]\nheight = 8\n", "scene.toml: output.render.height: must be an integer in [16, 8192], got 8"),
    ("[output.log]\ntubes = 1\n", "scene.toml: output.log.tubes: expected a boolean (true or false), got integer 1"),
    ("[output]\npreview = \"yes\"\n", "scene.toml: output.preview: expected a boolean"),
])
def test_bad_scene_keys_name_the_file_and_key(extra, message):
    with pytest.raises(SceneError) as info:
        load(extra)
    assert str(info.value).startswith(message)
