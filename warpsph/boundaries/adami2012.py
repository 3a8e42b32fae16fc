"""Wall pressure of Adami, Hu & Adams 2012, "A generalized wall boundary condition for smoothed
particle hydrodynamics" (J. Comput. Phys. 231:7057), on boundary particles sampled as in
Akinci et al. 2012 (a shell of the fluid lattice, ⌈h/Δx⌉ layers thick, each of mass Ψ_b = m).

Each boundary particle b takes the pressure extrapolated from the fluid around it, hydrostatics
included (eq. 27 with walls at rest):

    p_b = (Σ_f p_f W_bf + g·Σ_f ρ_f (x_b − x_f) W_bf) / Σ_f W_bf,

and pushes fluid with the symmetric pressure force, as a fluid particle of that pressure and of
density ρ0 would. Mirroring the fluid particle's own pressure with both pair terms instead is not
energy-consistent with the continuity equation: it blows up a tank at rest.
"""

from __future__ import annotations

import warp as wp

from warpsph.boundaries import wall_sums
from warpsph.core.pairs import FluidPoint, WallPoint
from warpsph.core.terms import SphParams
from warpsph.kernels import poly6


@wp.func
def wall_pressure_term(
    r_bf: wp.vec3, support_radius: float, fluid_pressure: float, fluid_density: float, gravity: wp.vec3
):
    """One fluid neighbour's share (numerator, weight) of Adami 2012 eq. 27; r_bf = x_b − x_f (m)."""
    w = poly6(wp.dot(r_bf, r_bf), support_radius)
    return wp.vec2((fluid_pressure + fluid_density * wp.dot(gravity, r_bf)) * w, w)


@wp.func
def extrapolated_pressure_share(d: wp.vec3, own: FluidPoint, wall: WallPoint, params: SphParams):
    """Fluid particle ``own``'s share of eq. 27 in wall particle ``wall``, d = x_f − x_b (m)."""
    return wp.vec2(0.0), wall_pressure_term(-d, params.support_radius, own.pressure, own.density, own.body)


@wp.func
def extrapolated_pressure(wall: WallPoint, own: FluidPoint, params: SphParams):
    """p_b = max(eq. 27, 0) (Pa; 0 where no fluid reached it), at density ρ0."""
    sums = wall.sums
    return wp.where(sums[1] > 0.0, wp.max(sums[0] / sums[1], 0.0), 0.0), params.rest_density


class Adami2012:
    """Walls at the pressure extrapolated from the fluid around them (eq. 27)."""

    name = "adami2012"
    pressure_share = extrapolated_pressure_share
    wall_pressure = extrapolated_pressure

    def __init__(self, walls: int, device):
        self.sums = wall_sums(walls, device, gathers=True)

    @classmethod
    def create(cls, walls: int, device) -> Adami2012:
        return cls(walls, device)

    def begin_step(self) -> None:
        self.sums.zero_()
