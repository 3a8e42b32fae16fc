"""Müller, Charypar & Gross 2003 viscosity force (eq. 14) with the viscosity kernel's Laplacian."""

import warp as wp


@wp.func
def viscosity_acceleration(
    viscosity: float,
    mass_j: float,
    density_i: float,
    density_j: float,
    velocity_i: wp.vec3,
    velocity_j: wp.vec3,
    laplacian_w: float,
):
    """a_i += μ m_j (v_j − v_i) / (ρ_i ρ_j) ∇²W_ij (m/s²); μ is the dynamic viscosity (Pa·s).

    Müller 2003 eq. 14 divided by ρ_i; the pair force m_i a_i is antisymmetric, so momentum is
    conserved.
    """
    return (viscosity * mass_j * laplacian_w / (density_i * density_j)) * (velocity_j - velocity_i)
