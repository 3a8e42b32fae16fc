"""Smoothing kernels with compact support h, normalised for 3D (∫W dV = 1).

Müller, Charypar & Gross 2003, "Particle-Based Fluid Simulation for Interactive Applications"
(SCA 2003): poly6 (eq. 20) and its gradient, used here for the wall-pressure weights and the surface
normals; spiky (eq. 21) and its gradient for density and pressure (Müller uses poly6 for density,
but a poly6 density with a spiky pressure gradient is not energy-consistent, see the solver); the
Laplacian of the viscosity kernel (eq. 22). Akinci, Akinci & Teschner 2013, "Versatile Surface Tension and
Adhesion for SPH Fluids" (ACM TOG 32(6)): cohesion spline C (eq. 2).

Arguments: ``r_ij = x_i − x_j`` (m), ``r = |r_ij|`` (m), ``h`` the support radius (m).
Results are in 1/m³ (W), 1/m⁴ (∇W), 1/m⁵ (∇²W).
"""

import math

import numpy as np
import warp as wp

PI = wp.constant(math.pi)


@wp.func
def pow6(h: float):
    """h⁶ by multiplication (wp.pow is a library call, and kernels evaluate this for every pair)."""
    h3 = h * h * h
    return h3 * h3


@wp.func
def pow9(h: float):
    """h⁹ by multiplication."""
    h3 = h * h * h
    return h3 * h3 * h3


@wp.func
def poly6(r2: float, h: float):
    """Müller 2003 eq. 20: W = 315/(64π h⁹) (h² − r²)³ for r ≤ h, 0 beyond (no branch); takes r² (m²)."""
    d = wp.max(h * h - r2, 0.0)
    return 315.0 / (64.0 * PI * pow9(h)) * d * d * d


@wp.func
def poly6_gradient(r_ij: wp.vec3, r2: float, h: float):
    """∇ of Müller 2003 eq. 20: −945/(32π h⁹) (h² − r²)² r_ij; smooth, used for surface normals."""
    if r2 >= h * h:
        return wp.vec3(0.0)
    d = h * h - r2
    return (-945.0 / (32.0 * PI * pow9(h)) * d * d) * r_ij


@wp.func
def spiky(r: float, h: float):
    """Müller 2003 eq. 21: W = 15/(π h⁶)(h − r)³ for r ≤ h; peaked, so its gradient stays repulsive."""
    if r >= h:
        return 0.0
    d = h - r
    return 15.0 / (PI * pow6(h)) * d * d * d


@wp.func
def spiky_gradient(r_ij: wp.vec3, r: float, h: float):
    """∇ of Müller 2003 eq. 21 (spiky, W = 15/(π h⁶)(h − r)³): −45/(π h⁶)(h − r)² r_ij/r.

    Zero for coincident particles (r → 0), where the direction is undefined, so forces stay finite.
    Zero beyond h from max(h − r, 0), without a branch: the CPU's passes then need no test of r < h
    per pair, which it mispredicts for the quarter of listed pairs beyond h (docs/benchmarks.md).
    """
    d = wp.max(h - r, 0.0)
    g = -45.0 / (PI * pow6(h)) * d * d / wp.max(r, 1.0e-9 * h)
    return wp.where(r < 1.0e-9 * h, 0.0, g) * r_ij


@wp.func
def spiky_gradient_at(r_ij: wp.vec3, h: float):
    """:func:`spiky_gradient` at r_ij = x_i − x_j (m), its length taken here (m⁻⁴)."""
    return spiky_gradient(r_ij, wp.length(r_ij), h)


@wp.func
def density_rate_share(r_ij: wp.vec3, v_ij: wp.vec3, m: float, gradient_scale: float, h: float):
    """A neighbour of mass m's share of Dρ_i/Dt (kg/m³/s), m v_ij·∇W_ij (Monaghan 1992 eq. 2.15), at
    r_ij = x_i − x_j (m), v_ij = v_i − v_j (m/s), the gradient scaled by ``gradient_scale``."""
    return m * wp.dot(v_ij, gradient_scale * spiky_gradient_at(r_ij, h))


@wp.func
def viscosity_laplacian(r: float, h: float):
    """Laplacian of Müller 2003 eq. 22: ∇²W = 45/(π h⁶)(h − r) for r ≤ h, 0 beyond (no branch)."""
    return 45.0 / (PI * pow6(h)) * wp.max(h - r, 0.0)


@wp.func
def cohesion_spline(r: float, h: float):
    """Akinci 2013 eq. 2: C(r) = 32/(π h⁹) × {(h−r)³r³ for h/2 < r ≤ h; 2(h−r)³r³ − h⁶/64 for r ≤ h/2}."""
    if r >= h:
        return 0.0
    c = (h - r) * (h - r) * (h - r) * r * r * r
    if 2.0 * r <= h:
        c = 2.0 * c - pow6(h) / 64.0
    return 32.0 / (PI * pow9(h)) * c


def cohesion_volume_integral() -> float:
    """∫|C(r)| dV over the support (m³·m⁻³: the same for every h): 128 ∫₀¹ |c(u)| u² du with
    c(u) = (1−u)³u³, doubled minus 1/64 for u ≤ 1/2 (Akinci 2013 eq. 2 with r = u h)."""
    u = np.linspace(0.0, 1.0, 20001)
    c = (1.0 - u) ** 3 * u**3
    c = np.where(u <= 0.5, 2.0 * c - 1.0 / 64.0, c)
    return float(np.trapezoid(128.0 * np.abs(c) * u**2, u))


def lattice_offsets(spacing: float, support_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (n, 3) and distances of a cubic lattice's points within the support, centre included."""
    n = math.ceil(support_radius / spacing)
    g = np.arange(-n, n + 1) * spacing
    offsets = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    r = np.linalg.norm(offsets, axis=1)
    return offsets[r < support_radius], r[r < support_radius]


def lattice_spiky_sum(spacing: float, support_radius: float) -> float:
    """Σ_j W_spiky(x_i − x_j) (1/m³) over a full cubic lattice of the given spacing, i included.

    A particle of mass ρ0 / this sum has exactly the rest density on the lattice, so the initial
    state is at rest rather than a few per cent off (the sum is not 1/Δx³ for h = 2Δx).
    """
    _, r = lattice_offsets(spacing, support_radius)
    return float((15.0 / (math.pi * support_radius**6) * (support_radius - r) ** 3).sum())


def lattice_gradient_moment(spacing: float, support_radius: float) -> float:
    """Σ_j V_j (y_j − y_i) ∂W_spiky(x_i − x_j)/∂y_i over a full cubic lattice, V_j = 1/Σ W_spiky.

    A consistent gradient operator, ∇f_i ≈ Σ_j V_j (f_j − f_i) ∇W_ij, has this moment 1 (Bonet &
    Lok 1999, eq. 16: it must reproduce ∇y = e_y); for h = 2Δx it is below 1, so an uncorrected
    SPH pressure gradient would need a pressure several per cent above ρ g depth to hold a tank at
    rest. Dividing the spiky gradient by it is Bonet & Lok's correction evaluated once, for the
    lattice the particles start on.
    """
    offsets, r = lattice_offsets(spacing, support_radius)
    near = r > 0
    y, r = offsets[near, 1], r[near]
    # ∂_y W(x_i − x_j) with x_i = 0, x_j = offset: −45/(π h⁶)(h − r)² (−y_j)/r
    dwdy = -45.0 / (math.pi * support_radius**6) * (support_radius - r) ** 2 * (-y) / r
    return float((y * dwdy).sum() / lattice_spiky_sum(spacing, support_radius))
