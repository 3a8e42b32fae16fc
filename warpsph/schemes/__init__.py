"""Pressure schemes on the shared core, behind one interface (:class:`Scheme`) and found by name in
:data:`SCHEMES`, keyed by ``physics.solver``: the core builds the scheme it is handed from a narrow
:class:`SchemeSetup` and never imports a scheme module itself. A third scheme (IISPH, PBF, …) is a
module here with a class that meets :class:`Scheme` and one line in :data:`SCHEMES`.

In a substep the driver calls ``accelerations`` (after the neighbour lists are built: fill
``state.accel`` for the current positions), then chooses the time step, then calls ``correct``
(a pressure solve with that step's Δt, or nothing), then integrates.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import warp as wp

from warpsph.config import Physics
from warpsph.core.terms import Terms

SCHEMES = {"wcsph": "warpsph.schemes.wcsph:WCSPH", "dfsph": "warpsph.schemes.dfsph:DFSPH"}
"""``physics.solver`` → the scheme's class, as ``module:Class`` (imported when it is asked for)."""


@dataclass(frozen=True)
class SchemeSetup:
    """What a scheme is built from: the scene's active terms and physics, the state it shares with
    the core (whose ``scalars`` it named in ``SCALARS``), the device, and the fluid's starting
    pressures (Pa, per active particle; None: at rest)."""

    terms: Terms
    physics: Physics
    half: bool  # lists of each pair once (the CPU's) or both ways (a GPU's)
    state: object
    device: wp.context.Device
    pressures: np.ndarray | None = None


class Scheme(Protocol):
    """What a pressure scheme provides."""

    name: str
    SCALARS: tuple[str, ...]
    """Per-particle scalars the state carries for it through the cell sort and checkpoints."""
    sound_speed: float | None
    """The sound speed its time step is bound by (m/s): None for the scene's EOS, 0 for a solved pressure."""
    density_remedy: str
    """What the monitor tells a user whose run it stops for its density."""
    device_arrays: tuple[wp.array, ...]
    """Small device arrays a redone chunk restores and a checkpoint keeps (its counters)."""

    @classmethod
    def create(cls, setup: SchemeSetup) -> Scheme: ...

    def accelerations(self, sim) -> None: ...

    def correct(self, sim) -> None: ...

    def report(self) -> dict: ...


def scheme_class(solver: str) -> type[Scheme]:
    """The class of the scheme ``physics.solver`` names."""
    module, _, name = SCHEMES[solver].partition(":")
    return getattr(importlib.import_module(module), name)
