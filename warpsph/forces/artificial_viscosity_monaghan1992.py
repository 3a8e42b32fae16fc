"""Monaghan 1992, "Smoothed particle hydrodynamics" (ARA&A 30:543), eq. 4.1–4.2: artificial
viscosity, which damps the acoustic oscillations of weakly compressible SPH (only approaching
pairs are affected). α ≈ 0.01–0.1; the equivalent kinematic viscosity is ν ≈ α h_s c / 10 in 3-D
(α h_s c / 8 in 2-D).
"""

import warp as wp


@wp.func
def artificial_viscosity_acceleration(
    alpha: float,
    sound_speed: float,
    smoothing_length: float,
    mass_j: float,
    density_i: float,
    density_j: float,
    r_ij: wp.vec3,
    v_ij: wp.vec3,
    grad_w: wp.vec3,
):
    """a_i += −m_j Π_ij ∇W_ij, Π_ij = −α c h_s μ_ij / ρ̄_ij, μ_ij = v_ij·r_ij / (r² + 0.01 h_s²) if < 0."""
    vr = wp.min(wp.dot(v_ij, r_ij), 0.0)  # 0 for receding pairs, without a branch (a GPU's caller skips them)
    mu = smoothing_length * vr / (wp.dot(r_ij, r_ij) + 0.01 * smoothing_length * smoothing_length)
    pi_ij = -alpha * sound_speed * mu / (0.5 * (density_i + density_j))
    return -mass_j * pi_ij * grad_w
