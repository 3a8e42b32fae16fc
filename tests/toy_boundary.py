"""A toy boundary model, written as a newcomer would add one: this file and an entry in
``warpsph.registry`` (``tests/test_schemes.py`` adds it). Its wall particles mirror the fluid
particle's pressure and density, so both terms of the symmetric pair force act: twice the push of
Akinci 2012's one-sided wall."""

from __future__ import annotations

import warp as wp

from warpsph.boundaries import wall_sums
from warpsph.core.pairs import FluidPoint, WallPoint
from warpsph.core.terms import SphParams


@wp.func
def mirrored_pressure(wall: WallPoint, own: FluidPoint, params: SphParams):
    return own.pressure, own.density


class Mirror:
    name = "mirror"
    pressure_share = None
    wall_pressure = mirrored_pressure

    def __init__(self, walls: int, device):
        self.sums = wall_sums(walls, device, gathers=False)

    @classmethod
    def create(cls, walls: int, device) -> Mirror:
        return cls(walls, device)

    def begin_step(self) -> None:
        """Nothing gathered."""
