"""What bounds the fluid: the container's wall particles and the gates among them, the domain
(where particles may be, with its periodic axes), and the safety net that keeps particles out of
the wall material.

Walls are sampled as in Akinci et al. 2012 (a shell of the fluid lattice, ⌈h/Δx⌉ layers thick,
Ψ_b = m); the passes of a scheme see only the wall particles in the neighbour lists of fluid
particles, so the cost of walls is that of the wall the fluid touches.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from warpsph.config import Scene
from warpsph.core.cells import CELL_POINT_BYTES, CellGrid
from warpsph.geometry import box_lattice, obstacle_shell
from warpsph.shapes import ContainerGeometry, Shape, wall_functions


@wp.struct
class Domain:
    """Where particles may be: the box [lo, hi] (m), unbounded along periodic axes, which wrap
    positions into [origin, origin + period) instead (period 0 on the other axes)."""

    lo: wp.vec3
    hi: wp.vec3
    origin: wp.vec3
    period: wp.vec3


@wp.func
def outside(x: wp.vec3, domain: Domain):
    """Whether x (m) lies outside the domain box (an "out" particle)."""
    lo = domain.lo
    hi = domain.hi
    return x[0] < lo[0] or x[1] < lo[1] or x[2] < lo[2] or x[0] > hi[0] or x[1] > hi[1] or x[2] > hi[2]


@wp.func
def wrap_periodic(x: wp.vec3, domain: Domain):
    """x (m) moved by whole periods into [origin, origin + period) along each periodic axis."""
    out = x
    for a in range(3):
        length = domain.period[a]
        if length > 0.0:
            out[a] = x[a] - length * wp.floor((x[a] - domain.origin[a]) / length)
    return out


@functools.cache
def keep_inside_function(kind: int) -> wp.Function:
    """keep_inside(shape, x, v, thickness) for a container of ``kind`` (``wall_functions``)."""
    distance, in_wall, outward_normal = wall_functions(kind)

    @wp.func
    def keep_inside(shape: Shape, x: wp.vec3, v: wp.vec3, thickness: float):
        """Move a particle that entered the wall material back to the wall's surface, and drop its
        velocity into the wall. A safety net for the rare free-surface particle at a wall, whose
        clamped zero pressure gets no push from the boundary particles; returns (x, v) (m, m/s).
        """
        xo = x
        vo = v
        if wp.static(in_wall)(shape, x, thickness):
            n = wp.static(outward_normal)(shape, x, 0.05 * thickness)
            xo = x - (wp.static(distance)(shape, x) + 1.0e-4 * thickness) * n
            vo = v - wp.max(wp.dot(v, n), 0.0) * n
        return wp.spatial_vector(xo, vo)

    return keep_inside


def periods(scene: Scene) -> dict[int, float]:
    """Periodic axis → period (m): the box container's extent along it."""
    c = scene.container
    axes = ("xyz".index(a) for a in scene.periodic)
    return {k: c.scale * (c.max[k] - c.min[k]) for k in axes}


def make_domain(scene: Scene, container: ContainerGeometry | None) -> tuple[Domain, tuple[np.ndarray, np.ndarray]]:
    """The domain struct and its (lo, hi) box on the host: the container padded by
    ``monitor.domain_margin`` of its size, unbounded along periodic axes; everywhere without one."""
    domain = Domain()
    lo, hi = np.full(3, -1e30), np.full(3, 1e30)
    origin, period = np.zeros(3), np.zeros(3)
    if container is not None:
        c_lo, c_hi = container.bounds()
        pad = scene.monitor.domain_margin * float(np.max(np.subtract(c_hi, c_lo)))
        lo, hi = np.subtract(c_lo, pad), np.add(c_hi, pad)
        for axis, length in periods(scene).items():
            lo[axis], hi[axis] = -1e30, 1e30
            origin[axis], period[axis] = c_lo[axis], length
    domain.lo, domain.hi = wp.vec3(*lo), wp.vec3(*hi)
    domain.origin, domain.period = wp.vec3(*origin), wp.vec3(*period)
    return domain, (lo, hi)


@wp.kernel(enable_backward=False)
def place_gate_particles(
    origin: wp.array(dtype=wp.vec3),
    velocity: wp.array(dtype=wp.vec3),
    start_time: wp.array(dtype=float),
    clock: wp.array(dtype=wp.float64),
    first: int,
    wall_x: wp.array(dtype=wp.vec3),
    wall_v: wp.array(dtype=wp.vec3),
):
    """Wall particles of the gates at the clock's time t: x = x0 + v · max(0, t − t_start) (m),
    moving at v once started (m/s)."""
    k = wp.tid()
    elapsed = float(clock[0]) - start_time[k]
    v = wp.vec3(0.0)
    if elapsed > 0.0:
        v = velocity[k]
    wall_x[first + k] = origin[k] + velocity[k] * wp.max(elapsed, 0.0)
    wall_v[first + k] = v


@dataclass
class Gates:
    """The scene's gates as wall particles: where each starts (m), its velocity (m/s) and start
    time (s), and the index of the first of them among the wall particles."""

    origin: wp.array
    velocity: wp.array
    start_time: wp.array
    first: int

    @classmethod
    def from_scene(cls, scene: Scene, first: int) -> Gates:
        dx = scene.particles.spacing
        points, velocities, starts = [], [], []
        for gate in scene.gates:  # at least one support radius thick, so never empty
            lattice = box_lattice(gate.min, gate.max, dx)
            points.append(lattice)
            velocities.append(np.broadcast_to(gate.velocity, lattice.shape))
            starts.append(np.full(len(lattice), gate.start_time))
        return cls(
            wp.array(np.concatenate(points), dtype=wp.vec3),
            wp.array(np.concatenate(velocities), dtype=wp.vec3),
            wp.array(np.concatenate(starts), dtype=float),
            first,
        )


def wall_bodies(scene: Scene, container: ContainerGeometry) -> tuple[list[np.ndarray], list[int]]:
    """The wall particles' positions (m) of each body, the container's, its obstacles' and its
    gates' (at rest), and each body's index (:func:`body_index`)."""
    spacing, h = scene.particles.spacing, scene.particles.support_radius
    thickness = math.ceil(h / spacing) * spacing
    bodies = [container.sample_walls(spacing, h)]
    bodies += [obstacle_shell(o, spacing, thickness) for o in scene.obstacles]
    bodies += [box_lattice(g.min, g.max, spacing) for g in scene.gates]
    labels = [0] + [body_index(scene, f"obstacle:{o}") for o in range(len(scene.obstacles))]
    labels += [body_index(scene, f"gate:{g}") for g in range(len(scene.gates))]
    return bodies, labels


def body_index(scene: Scene, target: str) -> int:
    """The wall body a force probe's ``target`` names: 0 the container (``walls``), 1 + g the g-th
    gate (``gate:g``), 1 + (the gates) + o the o-th obstacle (``obstacle:o``)."""
    kind, _, number = target.partition(":")
    return {"walls": 0, "gate": 1, "obstacle": 1 + len(scene.gates)}[kind] + int(number or 0)


class Walls:
    """Wall particles of the container, its obstacles and its gates: positions x_b (m), velocities
    v_b (m/s, non-zero only for moving gates), Ψ_b (kg, Akinci 2012 eq. 5: ρ0/δ_b over the continued lattice
    = the fluid particle mass) and a cell table of them. What a boundary model gathers from the
    fluid is the model's own (:mod:`warpsph.boundaries`)."""

    def __init__(self, scene: Scene, container: ContainerGeometry, mass: float, layout, device):
        spacing, h = scene.particles.spacing, scene.particles.support_radius
        self.device, self.h = device, h
        self.container = container  # owns the wp.Mesh that the shape refers to
        self.shape = container.shape(device)
        self.thickness = math.ceil(h / spacing) * spacing
        # which body each wall particle belongs to (loads, :func:`body_index`); the moving ones
        # (gates) after the container's and the obstacles'
        bodies, labels = wall_bodies(scene, container)
        fixed = sum(len(b) for b in bodies[: 1 + len(scene.obstacles)])
        self.gates = Gates.from_scene(scene, first=fixed) if scene.gates else None
        self.target = np.repeat(labels, [len(b) for b in bodies]).astype(np.int32)
        points = np.concatenate(bodies)
        with wp.ScopedDevice(device):
            self.x = wp.array(points, dtype=wp.vec3)
            self.v = wp.zeros(len(points), dtype=wp.vec3)
            self.psi = wp.full(len(points), mass, dtype=float)
            self.cells = CellGrid(layout, len(points), device)
            self.cells.build(self.x, len(points))

    def __len__(self) -> int:
        return len(self.x)

    def nbytes(self) -> int:
        """Device bytes of the wall particles: x, v, Ψ and the cell table's point arrays."""
        return sum(a.capacity for a in (self.x, self.v, self.psi)) + CELL_POINT_BYTES * len(self)

    def move_gates(self, clock: wp.array) -> None:
        """Place the gates at the clock's time (the neighbour lists' skin covers their motion)."""
        if self.gates is None:
            return
        g = self.gates
        wp.launch(
            place_gate_particles,
            len(g.origin),
            inputs=(g.origin, g.velocity, g.start_time, clock, g.first),
            outputs=(self.x, self.v),
            device=self.device,
        )

    def rebucket(self) -> None:
        """Re-bucket the wall particles where gates moved them (for a neighbour-list build)."""
        if self.gates is not None:
            self.cells.build(self.x, len(self))
