"""Wall pressure of Adami, Hu & Adams 2012, "A generalized wall boundary condition for smoothed
particle hydrodynamics" (J. Comput. Phys. 231:7057), on boundary particles sampled as in
Akinci et al. 2012 (a shell of the fluid lattice, ⌈h/Δx⌉ layers thick, each of mass Ψ_b = m).

Each boundary particle b takes the pressure extrapolated from the fluid around it, hydrostatics
included (eq. 27 with walls at rest):

    p_b = (Σ_f p_f W_bf + g·Σ_f ρ_f (x_b − x_f) W_bf) / Σ_f W_bf,

and pushes fluid with the symmetric pressure force, as a fluid particle of that pressure would.
Mirroring the fluid particle's own pressure instead (Akinci 2012, eq. 10) is not energy-consistent
with the continuity equation: with both pair terms it blows up a tank at rest, with one it
doubles the pressure at the floor.
"""

import warp as wp

from warpsph.kernels import poly6


@wp.func
def wall_pressure_term(
    r_bf: wp.vec3, support_radius: float, fluid_pressure: float, fluid_density: float, gravity: wp.vec3
):
    """One fluid neighbour's share (numerator, weight) of Adami 2012 eq. 27; r_bf = x_b − x_f (m)."""
    w = poly6(wp.dot(r_bf, r_bf), support_radius)
    return wp.vec2((fluid_pressure + fluid_density * wp.dot(gravity, r_bf)) * w, w)
