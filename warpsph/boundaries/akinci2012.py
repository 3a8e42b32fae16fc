"""Boundary particles of Akinci et al. 2012, "Versatile rigid-fluid coupling for incompressible
SPH" (ACM TOG 31(4):62): a wall particle pushes a fluid particle with the fluid particle's own
pressure, one-sided (eq. 10):

    a_i = −Ψ_b (p_i/ρ_i²) ∇W_ib,

so it keeps nothing of its own; SPlisHSPlasH pairs its WCSPH and DFSPH with these walls. Against
WCSPH's symmetric pair force this is the wall term with p_b = 0.
"""

from __future__ import annotations

import warp as wp

from warpsph.boundaries import wall_sums
from warpsph.core.pairs import FluidPoint, WallPoint
from warpsph.core.terms import SphParams


@wp.func
def own_pressure_only(wall: WallPoint, own: FluidPoint, params: SphParams):
    """p_b = 0 at ρ0: of the pair force only the fluid particle's own p_i/ρ_i² term is left (eq. 10)."""
    return 0.0, params.rest_density


class Akinci2012:
    """Walls that push with the fluid particle's own pressure (eq. 10)."""

    name = "akinci2012"
    pressure_share = None
    wall_pressure = own_pressure_only

    def __init__(self, walls: int, device):
        self.sums = wall_sums(walls, device, gathers=False)

    @classmethod
    def create(cls, walls: int, device) -> Akinci2012:
        return cls(walls, device)

    def begin_step(self) -> None:
        """Nothing gathered."""
