"""Akinci, Akinci & Teschner 2013 surface tension: cohesion (eq. 1) plus curvature (eq. 4)."""

import warp as wp

from warpsph.kernels import cohesion_spline, poly6_gradient


@wp.func
def surface_normal_term(r_ij: wp.vec3, r2: float, support_radius: float, mass_j: float, density_j: float):
    """One neighbour's share of Akinci 2013 eq. 3, n_i = h Σ_j m_j/ρ_j ∇W_ij (dimensionless)."""
    return (support_radius * mass_j / density_j) * poly6_gradient(r_ij, r2, support_radius)


@wp.func
def surface_tension_acceleration(
    coefficient: float,
    rest_density: float,
    mass_j: float,
    density_i: float,
    density_j: float,
    r_ij: wp.vec3,
    r: float,
    normal_i: wp.vec3,
    normal_j: wp.vec3,
    support_radius: float,
):
    """a_i += K_ij (−γ m_j C(r) r_ij/r − γ (n_i − n_j)), K_ij = 2ρ0/(ρ_i + ρ_j) (Akinci 2013, eq. 5).

    The cohesion term (eq. 1) vanishes for coincident particles, so the force stays finite.
    """
    k_ij = 2.0 * rest_density / (density_i + density_j)
    cohesion = wp.vec3(0.0)
    if r > 1.0e-9 * support_radius:
        cohesion = (-coefficient * mass_j * cohesion_spline(r, support_radius) / r) * r_ij
    curvature = -coefficient * (normal_i - normal_j)
    return k_ij * (cohesion + curvature)
