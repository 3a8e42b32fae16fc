"""What the core asks of the models that plug into it, found by name in :mod:`warpsph.registry`:
a pressure scheme (:class:`Scheme`, built from a narrow :class:`SchemeSetup`) and a boundary model
(:class:`BoundaryModel`). The core calls them through these interfaces and imports none of them.

In a substep the driver calls the scheme's ``accelerations`` (after the neighbour lists are built:
fill ``state.accel`` for the current positions), then chooses the time step, then calls its
``correct`` (a pressure solve with that step's Δt, or nothing), then integrates; the boundary
model's ``begin_step`` comes first in the scheme's density pass. The scheme calls
``sim.pressure_known()`` once a substep, as soon as ``state.pressure`` holds the pressure of the
state the substep started from (the probes sample it then, in a launch of their own), or, where
its next pass reads that state, runs the probes' sums as that pass's first threads
(``sim.sampling_pass()``: WCSPH's accelerations); a scheme that does neither has them sampled
before the integration. A scheme's pass that runs before the sums may also run the probes'
schedule for the substep (which are due, and their row) as its first threads
(``sim.scheduling_pass()``: WCSPH's density pass); otherwise the driver launches it after the
scheme's ``accelerations``, before the time step moves the clock on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import warp as wp

from warpsph.config import Physics
from warpsph.core.terms import Terms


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

    def written_pressure(self, sim) -> wp.array:
        """The pressure a frame writes and a user reads (Pa, a device array of the state's rows)."""
        ...

    def report(self) -> dict: ...


class BoundaryModel(Protocol):
    """What a boundary model provides (:mod:`warpsph.boundaries`). Its ``wp.func`` members are
    compiled into the passes of the schemes it pairs with (``registry.UNPAIRED`` lists the pairs
    refused, with why)."""

    name: str
    pressure_share: wp.Function | None
    """pair(d, own, wall, params) → (vec2 0, vec2 share): what fluid particle ``own`` (its density
    and pressure known, ``own.body`` the gravity it feels) deposits in the wall particle's ``sums``
    after the density pass, d = x_i − x_b (m); None: the model gathers nothing."""
    wall_pressure: wp.Function
    """(wall, own, params) → (p_b, ρ_b): the pressure (Pa) and density (kg/m³) wall particle
    ``wall`` (a :class:`~warpsph.core.pairs.WallPoint`, its ``sums`` read) presents to fluid
    particle ``own``."""
    sums: wp.array
    """Per wall particle (vec2), what ``pressure_share`` gathers; one placeholder row without it."""

    @classmethod
    def create(cls, walls: int, device: wp.context.Device) -> BoundaryModel: ...

    def begin_step(self) -> None:
        """Clear what the model gathers in a step, before the density pass."""
