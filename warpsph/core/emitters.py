"""Emitters: nozzles that release layers of particles into the state's reserve at set times."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpsph.config import Emitter
from warpsph.geometry import nozzle_layer


@dataclass
class EmitterSchedule:
    """When an emitter releases its next layer, and the layer it releases (host side)."""

    layer: np.ndarray  # (n, 3) positions of one layer (m)
    velocity: np.ndarray  # (3,) m/s
    interval: float  # s between layers: the layer's lattice volume / Q
    next_time: float  # s
    end_time: float  # s

    @classmethod
    def from_emitter(cls, emitter: Emitter, spacing: float) -> EmitterSchedule:
        layer = nozzle_layer(emitter, spacing)
        direction = np.asarray(emitter.direction, float) / np.linalg.norm(emitter.direction)
        interval = len(layer) * spacing**3 / emitter.flow_rate
        # layer k leaves at start + (k + ½) interval: the emitted volume is within half a layer of Q t
        first = emitter.start_time + 0.5 * interval
        return cls(layer, emitter.speed * direction, interval, first, emitter.end_time)

    @property
    def layers(self) -> int:
        """Layers still to leave in the window (at next_time + k interval < end_time)."""
        return max(0, math.ceil((self.end_time - self.next_time) / self.interval))

    @property
    def reserve(self) -> int:
        """Particles this emitter can release in its window (a layer's more, for round-off)."""
        return len(self.layer) * (self.layers + 1)

    def due(self, t: float) -> bool:
        """Whether a layer is due by time ``t`` (s)."""
        return self.next_time <= t + 1e-12 and self.next_time < self.end_time

    def pending(self) -> float:
        """Time (s) of the next layer, or inf when the window is over."""
        return self.next_time if self.next_time < self.end_time else math.inf
