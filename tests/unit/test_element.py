"""The element's derivatives: exact tangent, energy gradient, moment-load Jacobians and strains.

Every check compares ropekit against finite differences or against the kinematics of the frame
field (its Darboux vector), never against ropekit's own numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from element_models import CENTERLINES, central_jacobian, model_on, random_state

import ropekit as rk
from ropekit.fem.assembly import Assembler
from ropekit.fem.element import point_strains, roll_angle, section_frames
from ropekit.fem.loads import MomentLoads
from ropekit.fem.mesh import point_z

@pytest.mark.parametrize("name", list(CENTERLINES))
@pytest.mark.parametrize("seed", [0, 1])
def test_tangent_equals_central_differences_of_the_force(name, seed):
    """K of Assembler.force_and_tangent equals central differences of Assembler.force.

    SOURCE: central finite differences, step 1e-6 on O(0.1) unknowns.
    TOLERANCE: 1e-6 of max |K|: the truncation error is O(h^2) = 1e-12 and the round-off
    O(eps |f| / h) = 1e-10 relative, so 1e-6 is far above both yet far below the O(1)
    relative error that a missing or wrong term of the tangent produces.
    """
    model = model_on(name)
    assembler = Assembler(model.mesh)
    q = random_state(model, seed)
    f, k = assembler.force_and_tangent(q)
    k = k.toarray()
    k_fd = central_jacobian(assembler.force, q, 1e-6)
    err = np.abs(k - k_fd).max() / np.abs(k).max()
    print(f"\n{name} seed {seed}: max |K - K_fd| / max |K| = {err:.1e}")
    assert err < 1e-6
    np.testing.assert_allclose(f, assembler.force(q), rtol=0, atol=1e-12 * np.abs(f).max())
    assert np.abs(k - k.T).max() <= 1e-12 * np.abs(k).max()


@pytest.mark.parametrize("name", list(CENTERLINES))
def test_force_is_the_gradient_of_the_energy(name):
    """Assembler.force is dPi/dq: its product with a random direction equals the central
    difference of Assembler.energy along that direction.

    SOURCE: central finite difference of the energy, step 1e-6.
    TOLERANCE: 1e-7 relative to |f| |dq| (truncation 1e-12, round-off eps Pi / h ~ 1e-10).
    """
    model = model_on(name)
    assembler = Assembler(model.mesh)
    rng = np.random.default_rng(7)
    q = random_state(model, 3)
    dq = rng.standard_normal(len(q))
    h = 1e-6
    fd = (assembler.energy(q + h * dq) - assembler.energy(q - h * dq)) / (2.0 * h)
    exact = assembler.force(q) @ dq
    assert abs(fd - exact) <= 1e-7 * np.linalg.norm(assembler.force(q)) * np.linalg.norm(dq)


@pytest.mark.parametrize("name", ["line", "helix", "ring"])
@pytest.mark.parametrize("follower", [False, True])
def test_moment_load_jacobian_equals_central_differences(name, follower):
    """MomentLoads.evaluate's Jacobian equals central differences of its generalized force,
    for dead and follower moments at a node and inside an element.

    SOURCE: central finite differences, step 1e-6.
    TOLERANCE: 1e-6 of max |J| (as for the stiffness tangent).
    """
    length = CENTERLINES[name].length
    loads = [rk.PointMoment("r", 0.57 * length, [0.3, -0.5, 0.7], follower=follower),
             rk.PointMoment("r", 0.4 * length, [-0.2, 0.6, 0.1], follower=follower)]
    model = model_on(name, loads)
    moments = MomentLoads(model)
    q = random_state(model, 11)
    f, jac = moments.evaluate(q)
    jac = jac.toarray()
    jac_fd = central_jacobian(lambda x: moments.evaluate(x, with_jacobian=False)[0], q, 1e-6)
    err = np.abs(jac - jac_fd).max() / np.abs(jac).max()
    print(f"\n{name} follower={follower}: max |J - J_fd| / max |J| = {err:.1e}")
    assert err < 1e-6
    np.testing.assert_allclose(f, moments.evaluate(q, with_jacobian=False)[0], atol=1e-14)


def _axial(skew_matrix):
    return 0.5 * np.array([skew_matrix[2, 1] - skew_matrix[1, 2], skew_matrix[0, 2] - skew_matrix[2, 0],
                           skew_matrix[1, 0] - skew_matrix[0, 1]])


def _global_frame(model, q, s):
    pts = model.mesh.rod_points(0, np.atleast_1d(s))
    z = point_z(pts, q)
    pole = model.mesh.reference_chart.at(pts.element)
    return (section_frames(z[:, 0:3], z[:, 6], pole) @ pts.frames)[0]


@pytest.mark.parametrize("name", ["line", "helix"])
@pytest.mark.parametrize("follower", [False, True])
def test_moment_load_is_the_virtual_work_of_the_moment(name, follower):
    """The generalized force of a point moment does the virtual work M . delta_theta, with
    delta_theta the virtual rotation of the section frame at the load point.

    SOURCE: the definition of a moment's virtual work (paper Eq. 9: the moment is conjugate to
    the virtual rotations). delta_theta is measured independently from central differences of
    the deformed frame: delta_frame = [delta_theta]x frame. A dead moment has fixed global
    components M; a follower moment has fixed section components (its reference-frame
    components T0 M), so its global value is sum_k (T0 M)_k i_k.
    TOLERANCE: 1e-7 relative (central differences with step 1e-6).
    """
    centerline = CENTERLINES[name]
    at = 0.6 * centerline.length
    moment = np.array([0.3, -0.5, 0.7])
    model = model_on(name, [rk.PointMoment("r", at, moment, follower=follower)])
    rng = np.random.default_rng(5)
    q = random_state(model, 2, amplitude=0.2)
    f, _ = MomentLoads(model).evaluate(q)
    for _ in range(3):
        dq = rng.standard_normal(len(q))
        h = 1e-6
        frame = _global_frame(model, q, at)
        dframe = (_global_frame(model, q + h * dq, at) - _global_frame(model, q - h * dq, at)) / (2 * h)
        spin = dframe.T @ frame  # columns: d(i_k) = [dtheta]x i_k  ->  spin = [dtheta]x
        assert np.abs(spin + spin.T).max() < 1e-7
        dtheta = _axial(spin)
        m_global = frame.T @ (centerline.evaluate([at]).frames[0] @ moment) if follower else moment
        assert abs(f @ dq - m_global @ dtheta) <= 1e-7 * np.linalg.norm(moment) * np.linalg.norm(dtheta)


def _smooth_field(s):
    """Deformed tangent in reference components and roll angle along s (smooth, generic)."""
    a = np.array([np.cos(1.5 * s), 0.45 * np.sin(1.5 * s), 0.4 * s]) * 1.02 \
        + np.array([0.0, 0.3, -0.2]) * np.sin(3.0 * s)
    return a, 0.3 * s + 0.2 * np.sin(2.0 * s)


@pytest.mark.parametrize("name", ["line", "helix"])
@pytest.mark.parametrize("pole", [[0.0, 0.0, 1.0], [0.3, -0.2, 0.9]])
def test_strains_are_the_darboux_components_of_the_frame(name, pole):
    """point_strains gives e = |a| - 1 and rho = the components of the deformed frame's
    Darboux vector (per unit reference length) in the deformed frame.

    SOURCE: differential geometry of the frame field, independent of the closed forms of
    Eq. 5-6: with the global frame (i1, i2, i3)(s) = section_frames(a, phi, p) T0(s),
    rho1 = i2' . i3, rho2 = i3' . i1, rho3 = i1' . i2 (central differences in s, step 1e-5);
    a' in z is the derivative of the reference COMPONENTS of a.
    TOLERANCE: 1e-8 (central-difference error h^2 ~ 1e-10 times O(1) derivatives).
    """
    centerline = CENTERLINES[name]
    p = np.asarray(pole) / np.linalg.norm(pole)
    h = 1e-5

    def frame(s):
        a, phi = _smooth_field(s)
        return section_frames(a[None], np.array([phi]), p[None])[0] @ centerline.evaluate([s]).frames[0]

    for s in (0.1, 0.5, 0.9):
        a, phi = _smooth_field(s)
        da = (_smooth_field(s + h)[0] - _smooth_field(s - h)[0]) / (2 * h)
        dphi = (_smooth_field(s + h)[1] - _smooth_field(s - h)[1]) / (2 * h)
        k = centerline.evaluate([s]).curvatures
        eps, _ = point_strains(np.concatenate([a, da, [phi, dphi]])[None], k, p[None])
        f0, df = frame(s), (frame(s + h) - frame(s - h)) / (2 * h)
        expected = [np.linalg.norm(a) - 1.0, df[1] @ f0[2], df[2] @ f0[0], df[0] @ f0[1]]
        np.testing.assert_allclose(eps[0], expected, rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", ["arc", "helix", "ring"])
def test_strain_formulas_are_objective_on_curved_references(name):
    """An EXACT rigid motion of a curved reference (not interpolated) has zero strain:
    the closed forms of Eq. 5-6 with the k terms are objective.

    SOURCE: closed form; for r = Q R + t the deformed tangent in reference components is
    a(s) = T0(s) Q ix(s) and the roll phi(s) turns the chart's î2 onto T0 Q iy; a' and phi'
    by central differences in s (step 1e-5).
    TOLERANCE: 1e-8 (finite-difference error of a' and phi').
    """
    centerline = CENTERLINES[name]
    q_rot = Rotation.from_rotvec(np.radians(70.0) * np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)).as_matrix()
    p = np.array([0.0, 0.0, 1.0])
    h = 1e-5

    def field(s):
        t0 = centerline.evaluate([s]).frames[0]
        a = t0 @ q_rot @ t0[0]
        return a, roll_angle(a[None], (t0 @ q_rot @ t0[1])[None], p[None])[0]

    for s in np.linspace(0.1, 0.9, 5) * centerline.length:
        a, phi = field(s)
        da = (field(s + h)[0] - field(s - h)[0]) / (2 * h)
        dphi = (field(s + h)[1] - field(s - h)[1]) / (2 * h)
        k = centerline.evaluate([s]).curvatures
        eps, _ = point_strains(np.concatenate([a, da, [phi, dphi]])[None], k, p[None])
        np.testing.assert_allclose(eps[0] - np.concatenate([[0.0], k[0]]), 0.0, atol=1e-8)
