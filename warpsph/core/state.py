"""Particle state: what every scheme keeps per fluid particle, with room for what emitters add.

Arrays hold ``capacity`` rows; the first ``count`` are active and every kernel runs over those.
Rows are gathered in hash-grid cell order every substep (:meth:`ParticleState.reorder`), so a row
is not a particle: ``ids`` says which particle each row holds.
"""

from __future__ import annotations

import numpy as np
import warp as wp

FIELDS = {"position": "x", "velocity": "v", "density": "density", "pressure": "pressure",
          "acceleration": "accel", "id": "ids"}  # fmt: skip


@wp.kernel(enable_backward=False)
def gather_state(
    order: wp.array(dtype=int),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=float),
    ids: wp.array(dtype=wp.int32),
    x_out: wp.array(dtype=wp.vec3),
    v_out: wp.array(dtype=wp.vec3),
    density_out: wp.array(dtype=float),
    ids_out: wp.array(dtype=wp.int32),
):
    """Row k of the outputs ← row order[k] of the inputs (the state carried from step to step)."""
    k = wp.tid()
    i = order[k]
    x_out[k] = x[i]
    v_out[k] = v[i]
    density_out[k] = density[i]
    ids_out[k] = ids[i]


class ParticleState:
    """Positions x (m), velocities v (m/s), density ρ (kg/m³), pressure p (Pa), acceleration a
    (m/s²) and ids of up to ``capacity`` particles; surface normals only when a scheme asks."""

    def __init__(
        self,
        positions: np.ndarray,
        velocities: np.ndarray,
        densities: np.ndarray,
        capacity: int,
        device,
        normals: bool = False,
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
            self._spare = tuple(wp.empty_like(a) for a in (self.x, self.v, self.density, self.ids))
            self._saved = tuple(wp.empty_like(a) for a in (self.x, self.v, self.density, self.ids))

    def reorder(self, order: wp.array) -> None:
        """Gather the carried state (x, v, ρ, ids) in ``order`` (no host synchronisation). The arrays
        stay the same (gathered into a spare, then copied back), so captured graphs that refer to
        them stay valid whether or not a reorder ran."""
        state = (self.x, self.v, self.density, self.ids)
        n = self.count
        wp.launch(gather_state, n, inputs=(order, *state), outputs=self._spare, device=self.device)
        for target, gathered in zip(state, self._spare):
            wp.copy(target, gathered, count=n)

    def save(self) -> None:
        """Copy the carried state aside (the start of a chunk that may have to be redone)."""
        for saved, array in zip(self._saved, (self.x, self.v, self.density, self.ids)):
            wp.copy(saved, array, count=self.count)

    def restore(self) -> None:
        for saved, array in zip(self._saved, (self.x, self.v, self.density, self.ids)):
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
            ):
                wp.copy(array, wp.array(values, dtype=array.dtype), dest_offset=start, count=k)
        self.count += k

    def field(self, name: str) -> np.ndarray:
        """A field of the active rows as a host array: position, velocity, density, pressure,
        acceleration or id."""
        return getattr(self, FIELDS[name])[: self.count].numpy()

    def nbytes_per_particle(self) -> int:
        arrays = [self.x, self.v, self.density, self.ids, self.pressure, self.accel, *self._spare, *self._saved]
        if self.normal is not None:
            arrays.append(self.normal)
        return sum(a.capacity for a in arrays) // max(self.capacity, 1)
