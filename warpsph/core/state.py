"""Particle state: what every scheme keeps per fluid particle, with room for what emitters add.

Arrays hold ``capacity`` rows; the first ``count`` are active and every kernel runs over those.
Rows are gathered in cell order at every list build (:meth:`ParticleState.reorder`), so a row
is not a particle: ``ids`` says which particle each row holds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import warp as wp

from warpsph.core.pairs import FluidFields

FIELDS = {"position": "x", "velocity": "v", "density": "density", "pressure": "pressure",
          "acceleration": "accel", "id": "ids"}  # fmt: skip


@wp.kernel(enable_backward=False)
def gather(order: wp.array(dtype=int), source: wp.array(dtype=Any), out: wp.array(dtype=Any)):
    """out[k] ← source[order[k]], for any element type."""
    k = wp.tid()
    out[k] = source[order[k]]


class ParticleState:
    """Positions x (m), velocities v (m/s), density ρ (kg/m³), pressure p (Pa), acceleration a
    (m/s²) and ids of up to ``capacity`` particles; surface normals only when a scheme asks, and
    the scalar fields a scheme carries from step to step (``scalars``, e.g. DFSPH's warm starts)."""

    def __init__(
        self,
        positions: np.ndarray,
        velocities: np.ndarray,
        densities: np.ndarray,
        capacity: int,
        device,
        normals: bool = False,
        scalars: tuple[str, ...] = (),
    ):
        self.device, self.capacity, self.count = device, capacity, len(positions)
        pad = capacity - self.count
        rest = float(densities[0]) if len(densities) else 0.0
        with wp.ScopedDevice(device):
            self.x = wp.array(np.concatenate([positions, np.zeros((pad, 3))]), dtype=wp.vec3)
            self.v = wp.array(np.concatenate([velocities, np.zeros((pad, 3))]), dtype=wp.vec3)
            self.density = wp.array(np.concatenate([densities, np.full(pad, rest)]), dtype=float)
            self.ids = wp.array(np.arange(capacity), dtype=wp.int32)
            self.pressure = wp.zeros(capacity, dtype=float)
            self.accel = wp.zeros(capacity, dtype=wp.vec3)
            self.normal = wp.zeros(capacity, dtype=wp.vec3) if normals else None
            self.scalars = {name: wp.zeros(capacity, dtype=float) for name in scalars}
            self._id_scratch = wp.empty_like(self.ids)
            self._saved = tuple(wp.empty_like(a) for a in self.carried())
        self._fields: dict[int, FluidFields] = {}

    def fields(self, kappa: wp.array | None = None) -> FluidFields:
        """The state's arrays as the passes read them (:class:`~warpsph.core.pairs.FluidFields`),
        with ``kappa`` as the κ a solve's pass reads; made once for each ``kappa`` (the arrays never
        change, see :meth:`reorder`)."""
        key = id(kappa)
        if key not in self._fields:
            fields = FluidFields()
            fields.x, fields.v, fields.accel = self.x, self.v, self.accel
            fields.density, fields.pressure = self.density, self.pressure
            if self.normal is not None:
                fields.normal = self.normal
            if kappa is not None:
                fields.kappa = kappa
            self._fields[key] = fields
        return self._fields[key]

    def carried(self) -> tuple[wp.array, ...]:
        """The arrays that travel with the particles: gathered in cell order, saved, checkpointed."""
        return (self.x, self.v, self.density, self.ids, *self.scalars.values())

    def reorder(self, order: wp.array) -> None:
        """Gather the carried state (x, v, ρ, ids, the scheme's scalars) in ``order`` (no host
        synchronisation). The acceleration and pressure arrays, which every step recomputes before
        it reads them, serve as the gather's scratch (then zeroed), so the state needs no second
        copy of itself; its arrays stay the same, and captured graphs that refer to them stay valid."""
        n = self.count
        scratch_of = {wp.vec3: self.accel, wp.float32: self.pressure, wp.int32: self._id_scratch}
        for source in self.carried():
            scratch = scratch_of[source.dtype]
            wp.launch(gather, n, inputs=(order, source), outputs=(scratch,), device=self.device)
            wp.copy(source, scratch, count=n)
        self.accel.zero_()
        self.pressure.zero_()

    def save(self) -> None:
        """Copy the carried state aside (the start of a chunk that may have to be redone)."""
        for saved, array in zip(self._saved, self.carried()):
            wp.copy(saved, array, count=self.count)

    def restore(self) -> None:
        for saved, array in zip(self._saved, self.carried()):
            wp.copy(array, saved, count=self.count)

    def append(self, positions: np.ndarray, velocity: np.ndarray, density: float, first_id: int) -> None:
        """Activate ``len(positions)`` reserve rows with these particles (the caller checked room)."""
        k, start = len(positions), self.count
        with wp.ScopedDevice(self.device):
            for array, values in (
                (self.x, positions),
                (self.v, np.tile(velocity, (k, 1))),
                (self.density, np.full(k, density)),
                (self.ids, np.arange(first_id, first_id + k)),
                *((a, np.zeros(k)) for a in self.scalars.values()),
            ):
                wp.copy(array, wp.array(values, dtype=array.dtype), dest_offset=start, count=k)
        self.count += k

    def field(self, name: str) -> np.ndarray:
        """A field of the active rows as a host array: position, velocity, density, pressure,
        acceleration or id."""
        return getattr(self, FIELDS[name])[: self.count].numpy()

    def nbytes_per_particle(self) -> int:
        arrays = [*self.carried(), self.pressure, self.accel, self._id_scratch, *self._saved]
        if self.normal is not None:
            arrays.append(self.normal)
        return sum(a.capacity for a in arrays) // max(self.capacity, 1)
