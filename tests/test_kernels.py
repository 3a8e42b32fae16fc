"""Kernel normalisation and symmetry, evaluated through the Warp functions the solver uses."""

import math

import numpy as np
import warp as wp

from warpsph.forces.artificial_viscosity_monaghan1992 import artificial_viscosity_acceleration
from warpsph.kernels import (
    cohesion_spline,
    poly6,
    poly6_gradient,
    spiky,
    spiky_gradient,
    viscosity_laplacian,
)
from warpsph.reader import scene_from_dict
from warpsph.run import build_solver

H = 0.02  # support radius (m)


@wp.kernel
def _evaluate(
    r_ij: wp.array(dtype=wp.vec3),
    h: float,
    w: wp.array(dtype=float),
    w_spiky: wp.array(dtype=float),
    grad_spiky: wp.array(dtype=wp.vec3),
    grad_poly6: wp.array(dtype=wp.vec3),
    laplacian: wp.array(dtype=float),
    cohesion: wp.array(dtype=float),
):
    i = wp.tid()
    d = r_ij[i]
    r = wp.length(d)
    w[i] = poly6(wp.dot(d, d), h)
    w_spiky[i] = spiky(r, h)
    grad_spiky[i] = spiky_gradient(d, r, h)
    grad_poly6[i] = poly6_gradient(d, wp.dot(d, d), h)
    laplacian[i] = viscosity_laplacian(r, h)
    cohesion[i] = cohesion_spline(r, h)


def evaluate(points: np.ndarray, h: float = H) -> dict[str, np.ndarray]:
    n = len(points)
    out = {
        "w": wp.zeros(n, dtype=float),
        "w_spiky": wp.zeros(n, dtype=float),
        "grad_spiky": wp.zeros(n, dtype=wp.vec3),
        "grad_poly6": wp.zeros(n, dtype=wp.vec3),
        "laplacian": wp.zeros(n, dtype=float),
        "cohesion": wp.zeros(n, dtype=float),
    }
    wp.launch(_evaluate, n, inputs=[wp.array(points, dtype=wp.vec3), h, *out.values()], device="cpu")
    return {k: v.numpy().astype(np.float64) for k, v in out.items()}


def test_poly6_and_spiky_integrate_to_one_by_quadrature():
    n = 120
    g = (np.arange(n) + 0.5) / n * 2 * H - H
    cell = (2 * H / n) ** 3
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    values = evaluate(pts)
    assert abs(values["w"].sum() * cell - 1.0) < 2e-3
    assert abs(values["w_spiky"].sum() * cell - 1.0) < 5e-3


def radial_points(r: np.ndarray) -> np.ndarray:
    direction = np.array([0.48, -0.6, 0.64])
    return r[:, None] * direction


def test_spiky_gradient_is_the_derivative_of_a_unit_kernel():
    # ∫W dV = ∫0^h |∇W(s)| (4π s³/3) ds for a radial kernel vanishing at h (integration by parts).
    s = (np.arange(4000) + 0.5) / 4000 * H
    magnitude = np.linalg.norm(evaluate(radial_points(s))["grad_spiky"], axis=1)
    integral = np.sum(magnitude * 4 * math.pi * s**3 / 3) * (H / 4000)
    assert abs(integral - 1.0) < 1e-4


def test_poly6_gradient_matches_finite_differences():
    r = np.array([0.1, 0.35, 0.6, 0.9]) * H
    eps = 1e-6
    pts = radial_points(r)
    unit = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    dw = (evaluate(radial_points(r + eps))["w"] - evaluate(radial_points(r - eps))["w"]) / (2 * eps)
    grad = evaluate(pts)["grad_poly6"]
    np.testing.assert_allclose(np.sum(grad * unit, axis=1), dw, rtol=2e-2)


def test_viscosity_laplacian_matches_the_mueller_viscosity_kernel():
    # W_visc(r) = 15/(2π h³)(−r³/(2h³) + r²/h² + h/(2r) − 1); ∇²W = W'' + 2W'/r.
    r = np.array([0.15, 0.4, 0.7, 0.95]) * H
    c = 15 / (2 * math.pi * H**3)
    d1 = c * (-3 * r**2 / (2 * H**3) + 2 * r / H**2 - H / (2 * r**2))
    d2 = c * (-3 * r / H**3 + 2 / H**2 + H / r**3)
    np.testing.assert_allclose(evaluate(radial_points(r))["laplacian"], d2 + 2 * d1 / r, rtol=1e-4)


def test_gradients_are_antisymmetric_and_vanish_outside_support():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-H, H, (500, 3))
    plus, minus = evaluate(pts), evaluate(-pts)
    for key in ("grad_spiky", "grad_poly6"):
        np.testing.assert_allclose(plus[key], -minus[key], atol=1e-6 * np.abs(plus[key]).max())
    outside = np.linalg.norm(pts, axis=1) >= H
    assert np.all(plus["w"][outside] == 0) and np.all(plus["grad_spiky"][outside] == 0)
    # the passes test no r < h for these: the accelerations of listed pairs beyond h rest on it
    assert np.all(plus["w_spiky"][outside] == 0) and np.all(plus["laplacian"][outside] == 0)
    assert np.all(plus["laplacian"][~outside] > 0)


def test_spiky_gradient_is_finite_for_coincident_particles():
    values = evaluate(np.zeros((1, 3)))
    assert np.all(np.isfinite(values["grad_spiky"])) and np.all(values["grad_spiky"] == 0)
    assert np.isfinite(values["cohesion"][0])


def test_cohesion_spline_is_continuous_and_compact():
    r = np.array([0.5 - 1e-4, 0.5 + 1e-4, 1.0]) * H
    c = evaluate(radial_points(r))["cohesion"]
    assert abs(c[0] - c[1]) < 1e-3 * abs(c[0])
    assert c[2] == 0.0
    # Akinci 2013 eq. 2 at r = 3h/4: 32/(π h⁹) (h/4)³ (3h/4)³
    expected = 32 / (math.pi * H**9) * (H / 4) ** 3 * (3 * H / 4) ** 3
    np.testing.assert_allclose(evaluate(radial_points(np.array([0.75 * H])))["cohesion"], [expected], rtol=1e-4)


def test_a_full_lattice_against_walls_is_at_rest_density_with_no_force():
    # A closed box filled with fluid on the lattice: with the calibrated mass and the wall shell,
    # every particle, those touching walls and corners included, is at ρ0 and feels no force.
    scene = scene_from_dict(
        {
            "name": "lattice",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.08, 0.06, 0.05]}],
            "container": {"type": "box", "min": [0, 0, 0], "max": [0.08, 0.06, 0.05]},
            "physics": {"gravity": [0, 0, 0]},
            "time": {"end_time": 1.0},
        }
    )
    solver = build_solver(scene)
    solver.substep(1.0)
    np.testing.assert_allclose(solver.field("density"), 1000.0, rtol=1e-5)
    assert np.abs(solver.field("acceleration")).max() < 0.05  # float32 round-off: < 0.5 % of g


@wp.kernel
def _artificial(r_ij: wp.array(dtype=wp.vec3), v_ij: wp.array(dtype=wp.vec3), h: float, out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    d = r_ij[i]
    grad = spiky_gradient(d, wp.length(d), h)
    out[i] = artificial_viscosity_acceleration(0.1, 20.0, 0.5 * h, 2.0e-3, 1000.0, 1010.0, d, v_ij[i], grad)


def test_artificial_viscosity_acts_on_approaching_pairs_only_as_monaghan_writes_it():
    rng = np.random.default_rng(5)
    d = rng.uniform(-0.6 * H, 0.6 * H, (200, 3))
    v = rng.uniform(-1.0, 1.0, (200, 3))
    out = wp.zeros(200, dtype=wp.vec3)
    wp.launch(_artificial, 200, inputs=[wp.array(d, dtype=wp.vec3), wp.array(v, dtype=wp.vec3), H, out], device="cpu")
    grad = evaluate(d)["grad_spiky"]
    hs, vr = 0.5 * H, np.einsum("ij,ij->i", v, d)
    mu = hs * vr / (np.einsum("ij,ij->i", d, d) + 0.01 * hs**2)
    pi_ij = -0.1 * 20.0 * mu / 1005.0
    expected = np.where((vr < 0)[:, None], -2.0e-3 * pi_ij[:, None] * grad, 0.0)
    got = out.numpy()
    assert np.all(got[vr >= 0] == 0) and (vr < 0).sum() > 50
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-6 * np.abs(expected).max())
