"""Time integration of the fluid particles."""

from __future__ import annotations

import functools

import warp as wp

from warpsph.core.boundaries import Domain, keep_inside_function, outside, wrap_periodic
from warpsph.core.terms import record_block_max
from warpsph.shapes import BOX, Shape
from warpsph.timestep import MAX_SPEED2


@functools.cache
def integrate_kernel(container_kind: int | None, periodic: bool) -> wp.Kernel:
    """Semi-implicit Euler: v ← v + a Δt, then x ← x + v Δt, with Δt = clock[1] (s); positions wrap
    across periodic faces; inside a container (of ``container_kind``; None: none) a particle that
    entered the wall is put back on its surface. A particle that has left the domain (a splash
    fallen out of an open container) stays where it left, at rest, as DualSPHysics excludes its
    "out" particles; it is not written to frames."""
    walls = container_kind is not None
    keep_inside = keep_inside_function(container_kind if walls else BOX)  # compiled in only with walls

    @wp.kernel(enable_backward=False, module="unique")
    def symplectic_euler(
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        accel: wp.array(dtype=wp.vec3),
        clock: wp.array(dtype=wp.float64),
        shape: Shape,
        wall_thickness: float,
        domain: Domain,
        n: int,
        stats: wp.array(dtype=float),
    ):
        i = wp.tid()
        speed2 = float(0.0)
        if i < n:  # launched over whole blocks (the speed's tile maximum)
            if outside(x[i], domain):
                v[i] = wp.vec3(0.0)
            else:
                dt = float(clock[1])
                vi = v[i] + accel[i] * dt
                xi = x[i] + vi * dt
                if wp.static(periodic):
                    xi = wrap_periodic(xi, domain)
                if wp.static(walls):
                    xv = wp.static(keep_inside)(shape, xi, vi, wall_thickness)
                    xi = wp.spatial_top(xv)
                    vi = wp.spatial_bottom(xv)
                v[i] = vi
                x[i] = xi
                speed2 = wp.dot(vi, vi)
        record_block_max(stats, MAX_SPEED2, speed2, i)

    return symplectic_euler
