"""Weakly compressible SPH (Becker & Teschner 2007) with Müller 2003 kernels.

The scheme's pressure comes from an equation of state, so one step is: density and pressure
(summation or continuity, then Tait or linear EOS) with the walls' extrapolated pressure gathered
on the way → (surface normals) → all accelerations in one pass → time step → semi-implicit Euler.
Its time step is bound by the sound speed (CFL on c + |v|), see :mod:`warpsph.timestep`.
"""

from __future__ import annotations

import functools

import warp as wp

from warpsph.core.accelerations import acceleration_kernel, normals_kernel
from warpsph.core.neighbors import (
    Neighbors,
    fluid_count,
    fluid_neighbor_quad,
    lane_group_sum,
    neighbours_a_turn,
    row_of_thread,
    separation,
    wall_count,
    wall_neighbor_pair,
    wall_pair_state,
)
from warpsph.core.terms import SphParams, Terms, ramped_gravity
from warpsph.forces.boundary_adami2012 import wall_pressure_term
from warpsph.forces.pressure import linear_pressure, tait_pressure
from warpsph.kernels import density_rate_share, spiky
from warpsph.schemes import SchemeSetup


@functools.cache
def density_kernel(terms: Terms, half: bool, lanes: int = 1) -> wp.Kernel:
    """ρ_i of every fluid particle, then p_i from the EOS (Pa), then p_i's share of the pressure of
    each wall particle within h (Adami 2012 eq. 27, gravity ramped as the fluid feels it).

    ``summation``: ρ_i = m W(0) + Σ_j m W_ij + Σ_b Ψ_b W_ib (Müller 2003 eq. 3; Akinci 2012 eq. 6)
    with the spiky kernel, whose gradient the pressure force uses: the pair is energy-consistent.
    (Poly6 density with a spiky pressure gradient is not, and blew a tank at rest apart within 0.2 s.)
    ``continuity``: ρ_i ← ρ_i + Δt [Σ_j m (v_i − v_j)·∇W_ij + Σ_b Ψ_b (v_i − v_b)·∇W_ib] (Monaghan
    1992, eq. 2.15), Δt = clock[1] being the step that just moved the particles with these velocities.
    ``half`` (pairs listed once, threads run in order): ``pressure`` starts zeroed and collects the
    pair shares of earlier rows (each share is the same from both sides) until the row's own p.
    ``lanes`` threads share a row (:func:`~warpsph.core.neighbors.row_of_thread`).
    """
    tait, clamp, boundary, summation = terms.tait, terms.clamp_negative_pressure, terms.boundary, terms.summation
    turn = neighbours_a_turn(half)

    @wp.func
    def density_share(d: wp.vec3, v_ij: wp.vec3, mass: float, params: SphParams):
        """A neighbour's share of ρ_i (summation, kg/m³) or of Dρ_i/Dt (continuity, kg/m³/s) at
        x_i − x_j = d (m), v_i − v_j = v_ij (m/s): of mass m_j for a fluid neighbour, Ψ_b for a wall
        particle."""
        h = params.support_radius
        if wp.static(summation):
            return mass * spiky(wp.length(d), h)
        return density_rate_share(d, v_ij, mass, params.gradient_scale, h)

    @wp.kernel(enable_backward=False, module="unique")
    def density_and_pressure(
        nbrs: Neighbors,
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        wall_x: wp.array(dtype=wp.vec3),
        wall_v: wp.array(dtype=wp.vec3),
        wall_psi: wp.array(dtype=float),
        params: SphParams,
        clock: wp.array(dtype=wp.float64),
        density: wp.array(dtype=float),
        pressure: wp.array(dtype=float),
        wall_sums: wp.array(dtype=wp.vec2),
    ):
        i, lane = row_of_thread(wp.tid(), lanes)
        xi = x[i]
        vi = v[i]
        h = params.support_radius
        rho = float(0.0)
        if wp.static(summation):
            if lane == 0:
                rho = params.mass * spiky(0.0, h)
        if wp.static(half):
            rho += pressure[i]
        c = fluid_count(nbrs, i)
        for s in range(lane * turn, c, lanes * turn):  # the turn's neighbours all read before any is used
            j0, j1, j2, j3, w1, w2, w3 = fluid_neighbor_quad(nbrs, i, s, c)
            x0 = x[j0]
            x1 = x[j1]
            v0 = vi
            v1 = vi
            if wp.static(not summation):
                v0 = v[j0]
                v1 = v[j1]
            x2, x3, v2, v3 = x1, x1, v1, v1
            if wp.static(turn == 4):
                x2 = x[j2]
                x3 = x[j3]
                if wp.static(not summation):
                    v2 = v[j2]
                    v3 = v[j3]
            share0 = density_share(separation(nbrs, xi, x0), vi - v0, params.mass, params)
            share1 = w1 * density_share(separation(nbrs, xi, x1), vi - v1, params.mass, params)
            rho += share0 + share1
            if wp.static(turn == 4):
                rho += w2 * density_share(separation(nbrs, xi, x2), vi - v2, params.mass, params)
                rho += w3 * density_share(separation(nbrs, xi, x3), vi - v3, params.mass, params)
            if wp.static(half):  # (two a turn)
                wp.atomic_add(pressure, j0, share0)
                wp.atomic_add(pressure, j1, share1)
        if wp.static(boundary):
            m = wall_count(nbrs, i)
            for s in range(2 * lane, m, 2 * lanes):  # two wall neighbours a turn, read before either is used
                b0, b1, w1, y0, y1, psi0, psi1 = wall_pair_state(nbrs, i, s, m, wall_x, wall_psi)
                u0 = vi
                u1 = vi
                if wp.static(not summation):
                    u0 = wall_v[b0]
                    u1 = wall_v[b1]
                rho += density_share(separation(nbrs, xi, y0), vi - u0, psi0, params)
                rho += w1 * density_share(separation(nbrs, xi, y1), vi - u1, psi1, params)
        if wp.static(lanes > 1):
            rho = lane_group_sum(rho, lanes)
        if wp.static(not summation):
            rho = density[i] + rho * float(clock[1])
        if wp.static(tait):
            p = tait_pressure(rho, params.rest_density, params.eos_stiffness, params.eos_gamma)
        else:
            p = linear_pressure(rho, params.rest_density, params.eos_stiffness)
        if wp.static(clamp):
            p = wp.max(p, 0.0)
        if lane == 0:
            density[i] = rho
            pressure[i] = p
        if wp.static(boundary):
            g = ramped_gravity(params.gravity, params.gravity_ramp_time, float(clock[0]))
            m = wall_count(nbrs, i)
            for s in range(2 * lane, m, 2 * lanes):
                b0, b1, w1 = wall_neighbor_pair(nbrs, i, s, m)
                d0 = separation(nbrs, xi, wall_x[b0])
                d1 = separation(nbrs, xi, wall_x[b1])
                # a GPU skips the atomics beyond h; the CPU adds their zeros (poly6 vanishes
                # there) rather than take a branch it mispredicts (the slab's density pass −7–9 %)
                if wp.static(half) or wp.dot(d0, d0) < h * h:
                    wp.atomic_add(wall_sums, b0, wall_pressure_term(-d0, h, p, rho, g))
                if wp.static(half) or (w1 > 0.0 and wp.dot(d1, d1) < h * h):
                    wp.atomic_add(wall_sums, b1, w1 * wall_pressure_term(-d1, h, p, rho, g))

    return density_and_pressure


class WCSPH:
    """The WCSPH pressure: an EOS of the density, then every force in one pass."""

    name = "wcsph"
    sound_speed: float | None = None  # the scene's EOS sets the time step's sound speed
    SCALARS: tuple[str, ...] = ()  # nothing carried from step to step but the state
    density_remedy = "raise the sound speed or lower time.cfl"
    device_arrays: tuple[wp.array, ...] = ()

    def __init__(self, terms: Terms, half: bool):
        self.terms, self.half = terms, half

    @classmethod
    def create(cls, setup: SchemeSetup) -> WCSPH:
        return cls(setup.terms, setup.half)

    def accelerations(self, sim) -> None:
        """Fill ``sim.state.accel`` for the particles' current positions (no host synchronisation)."""
        st, walls, nbrs, n = sim.state, sim.walls_view, sim.neighbors.view, sim.state.count
        lanes, density_lanes = sim.neighbors.lanes(n), sim.neighbors.lanes(n, density=True)
        if sim.walls is not None:
            sim.walls.sums.zero_()
        if self.half:  # the arrays that collect the shares of earlier rows
            st.pressure.zero_()
            st.accel.zero_()
            if st.normal is not None:
                st.normal.zero_()
        wp.launch(
            density_kernel(self.terms, self.half, density_lanes),
            density_lanes * n,
            inputs=(nbrs, st.x, st.v, walls.x, walls.v, walls.psi, sim.params, sim.clock),
            outputs=(st.density, st.pressure, walls.sums),
        )
        if self.terms.surface_tension:
            normals = normals_kernel(self.half, density_lanes)
            wp.launch(normals, density_lanes * n, inputs=(nbrs, st.x, st.density, sim.params, st.normal))
        wp.launch(
            acceleration_kernel(self.terms, True, self.half, lanes),
            lanes * n,
            inputs=(nbrs, st.x, st.v, st.density, st.pressure, st.normal, walls.x, walls.v, walls.psi, walls.sums,
                    sim.params, sim.clock),
            outputs=(st.accel, sim.stats),
        )  # fmt: skip

    def correct(self, sim) -> None:
        """Nothing: the EOS pressure was known before the time step."""

    def report(self) -> dict:
        return {}
