"""Weakly compressible SPH (Becker & Teschner 2007) with Müller 2003 kernels.

The scheme's pressure comes from an equation of state, so one step is: density and pressure
(summation or continuity, then Tait or linear EOS) with the walls' extrapolated pressure gathered
on the way → (surface normals) → all accelerations in one pass → time step → semi-implicit Euler.
Its time step is bound by the sound speed (CFL on c + |v|), see :mod:`warpsph.timestep`.
"""

from __future__ import annotations

import functools

import warp as wp

from warpsph import registry
from warpsph.core.accelerations import acceleration_kernel, normals_kernel
from warpsph.core.interfaces import SchemeSetup
from warpsph.core.neighbors import Neighbors, lane_group_sum, neighbours_a_turn, row_of_thread
from warpsph.core.pairs import (
    FluidFields,
    FluidPoint,
    WallFields,
    WallPoint,
    WallSums,
    fluid_gather,
    fluid_sum,
    wall_gather,
    wall_sum,
)
from warpsph.core.probes import Clocking, Sampling, schedule_into
from warpsph.core.terms import SphParams, Terms, ramped_gravity
from warpsph.forces.pressure import linear_pressure, tait_pressure
from warpsph.kernels import density_rate_share, spiky, spiky_gradient_at

CONTINUITY_FLOOR = 0.9  # × ρ0: the continuity density's floor, ten times the 1 % a WCSPH sound speed allows


@functools.cache
def density_kernel(terms: Terms, half: bool, lanes: int = 1, scheduled: bool = False) -> wp.Kernel:
    """ρ_i of every fluid particle, then p_i from the EOS (Pa), then what the boundary model gathers
    from it (Adami 2012: p_i's share of the pressure of each wall particle within h, eq. 27, gravity
    ramped as the fluid feels it).

    ``summation``: ρ_i = m W(0) + Σ_j m W_ij + Σ_b Ψ_b W_ib (Müller 2003 eq. 3; Akinci 2012 eq. 6)
    with the spiky kernel, whose gradient the pressure force uses: the pair is energy-consistent.
    (Poly6 density with a spiky pressure gradient is not, and blew a tank at rest apart within 0.2 s.)
    ``continuity``: ρ_i ← ρ_i + Δt [Σ_j m (v_i − v_j)·∇W_ij + Σ_b Ψ_b (v_i − v_b)·∇W_ib] (Monaghan
    1992, eq. 2.15), Δt = clock[1] being the step that just moved the particles with these velocities,
    and at least ``CONTINUITY_FLOOR`` ρ0. A spray particle with two or three neighbours, stretched,
    drifts to any density, to 0 and below (measured: −1 kg/m³ at the top of Lobovský's run-up),
    where m/ρ_j, the volume the δ-term weighs it by, is huge and of either sign: its neighbour's
    density then doubled in one step and the run blew up (docs/validation.md). A floor at ρ0 itself
    (where the pressure is clamped at 0 anyway) was measured too: raising the surface's particles
    through their small oscillations below ρ0 moved a settled tank's pressure by 8 %.
    ``half`` (pairs listed once, threads run in order): ``shares`` starts zeroed and collects the
    pair shares of earlier rows (each share is the same from both sides).
    ``lanes`` threads share a row (:func:`~warpsph.core.neighbors.row_of_thread`).
    ``scheduled``: the pass's first ``probe_threads`` threads run the probes' schedule for the
    substep (:func:`warpsph.core.probes.schedule_into`), which then needs no launch of its own.
    """
    tait, clamp, summation = terms.tait, terms.clamp_negative_pressure, terms.summation
    model = registry.boundary(terms.boundary) if terms.boundary else None
    diffusion, hydrostatic = terms.density_diffusion is not None, terms.density_diffusion == "fourtakas2019"
    reads = () if summation else ("v", "density") if diffusion else ("v",)  # a summation reads positions only

    @wp.func
    def density_share(d: wp.vec3, v_ij: wp.vec3, mass: float, params: SphParams):
        """A neighbour's share of ρ_i (summation, kg/m³) or of Dρ_i/Dt (continuity, kg/m³/s) at
        x_i − x_j = d (m), v_i − v_j = v_ij (m/s): of mass m_j for a fluid neighbour, Ψ_b for a wall
        particle."""
        h = params.support_radius
        if wp.static(summation):
            return mass * spiky(wp.length(d), h)
        return density_rate_share(d, v_ij, mass, params.gradient_scale, h)

    @wp.func
    def hydrostatic_difference(d: wp.vec3, g: wp.vec3, params: SphParams):
        """Δρ^H_ij (kg/m³) of Fourtakas 2019: the EOS's density of Δp = ρ0 g·x_ij, odd in x_ij
        (½[ρ(Δp) − ρ(−Δp)], equal to its Taylor series to second order)."""
        dp = params.rest_density * wp.dot(g, d)
        if wp.static(tait):
            b, n = params.eos_stiffness, 1.0 / params.eos_gamma
            above, below = wp.pow(wp.max(1.0 + dp / b, 0.0), n), wp.pow(wp.max(1.0 - dp / b, 0.0), n)
            return 0.5 * params.rest_density * (above - below)
        return dp / params.eos_stiffness

    @wp.func
    def diffusion_shares(d: wp.vec3, own: FluidPoint, other: FluidPoint, params: SphParams):
        """Molteni & Colagrossi 2009's δ-term for row i and for row j, (kg/m³/s)."""
        h = params.support_radius
        r2 = wp.dot(d, d)
        gradient = params.gradient_scale * spiky_gradient_at(d, h)
        difference = own.density - other.density
        if wp.static(hydrostatic):
            difference = difference - hydrostatic_difference(d, own.body, params)
        c = 2.0 * params.diffusion * params.mass * difference * wp.dot(d, gradient) / (r2 + 0.01 * h * h)
        return c / other.density, -c / own.density

    @wp.func
    def fluid_share(d: wp.vec3, own: FluidPoint, other: FluidPoint, params: SphParams):
        share = density_share(d, own.v - other.v, params.mass, params)
        if wp.static(diffusion):
            mine, theirs = diffusion_shares(d, own, other, params)
            return share + mine, share + theirs
        return share, share

    @wp.func
    def wall_share(d: wp.vec3, own: FluidPoint, wall: WallPoint, params: SphParams):
        share = density_share(d, own.v - wall.v, wall.psi, params)
        return share, share

    over_fluid = fluid_sum(fluid_gather(*reads), fluid_share, half, lanes, neighbours_a_turn(half))
    over_walls = wall_sum(wall_gather("psi", *(() if summation else ("v",))), wall_share, half, lanes)
    gathers = model is not None and model.pressure_share is not None
    scatter = wall_sum(wall_gather(), model.pressure_share, half, lanes, scatter=True) if gathers else None

    @wp.func
    def row_density(
        t: int,
        nbrs: Neighbors,
        fluid: FluidFields,
        walls: WallFields,
        params: SphParams,
        clock: wp.array(dtype=wp.float64),
        shares: wp.array(dtype=float),
        density: wp.array(dtype=float),
        pressure: wp.array(dtype=float),
    ):
        i, lane = row_of_thread(t, lanes)
        own = wp.static(fluid_gather(*reads))(fluid, i)
        if wp.static(hydrostatic):
            own.body = ramped_gravity(params.gravity, params.gravity_ramp_time, float(clock[0]))
        h = params.support_radius
        rho = float(0.0)
        if wp.static(summation):
            if lane == 0:
                rho = params.mass * spiky(0.0, h)
        if wp.static(half):
            rho += shares[i]
        rho = over_fluid(nbrs, i, lane, own, fluid, params, rho, float(0.0), shares)
        if wp.static(model is not None):
            rho = over_walls(nbrs, i, lane, own, walls, params, rho, float(0.0), shares)
        if wp.static(lanes > 1):
            rho = lane_group_sum(rho, lanes)
        if wp.static(not summation):
            rho = wp.max(density[i] + rho * float(clock[1]), CONTINUITY_FLOOR * params.rest_density)
        if wp.static(tait):
            p = tait_pressure(rho, params.rest_density, params.eos_stiffness, params.eos_gamma)
        else:
            p = linear_pressure(rho, params.rest_density, params.eos_stiffness)
        if wp.static(clamp):
            p = wp.max(p, 0.0)
        if lane == 0:
            density[i] = rho
            pressure[i] = p
        if wp.static(gathers):
            own.density = rho
            own.pressure = p
            own.body = ramped_gravity(params.gravity, params.gravity_ramp_time, float(clock[0]))
            wp.static(scatter)(nbrs, i, lane, own, walls, params, WallSums(), WallSums(), walls.sums)

    if not scheduled:

        @wp.kernel(enable_backward=False, module="unique")
        def density_and_pressure(
            nbrs: Neighbors,
            fluid: FluidFields,
            walls: WallFields,
            params: SphParams,
            clock: wp.array(dtype=wp.float64),
            shares: wp.array(dtype=float),
            density: wp.array(dtype=float),
            pressure: wp.array(dtype=float),
        ):
            row_density(wp.tid(), nbrs, fluid, walls, params, clock, shares, density, pressure)

        return density_and_pressure

    @wp.kernel(enable_backward=False, module="unique")
    def scheduled_density_and_pressure(
        nbrs: Neighbors,
        fluid: FluidFields,
        walls: WallFields,
        params: SphParams,
        clock: wp.array(dtype=wp.float64),
        shares: wp.array(dtype=float),
        clocking: Clocking,
        probe_threads: int,
        density: wp.array(dtype=float),
        pressure: wp.array(dtype=float),
    ):
        t = wp.tid()
        if t < probe_threads:
            schedule_into(t, clock, clocking)
            return
        row_density(t - probe_threads, nbrs, fluid, walls, params, clock, shares, density, pressure)

    return scheduled_density_and_pressure


class WCSPH:
    """The WCSPH pressure: an EOS of the density, then every force in one pass."""

    name = "wcsph"
    sound_speed: float | None = None  # the scene's EOS sets the time step's sound speed
    SCALARS: tuple[str, ...] = ()  # nothing carried from step to step but the state
    density_remedy = "raise the sound speed or lower time.cfl"
    device_arrays: tuple[wp.array, ...] = ()

    def __init__(self, terms: Terms, half: bool, capacity: int, device):
        self.terms, self.half = terms, half
        # the density shares of earlier rows (half lists): the density pass's own scratch
        self.shares = wp.zeros(capacity if half else 1, dtype=float, device=device)

    @classmethod
    def create(cls, setup: SchemeSetup) -> WCSPH:
        return cls(setup.terms, setup.half, setup.state.capacity, setup.device)

    def accelerations(self, sim) -> None:
        """Fill ``sim.state.accel`` for the particles' current positions (no host synchronisation)."""
        st, nbrs, n = sim.state, sim.neighbors.view, sim.state.count
        lanes, density_lanes = sim.neighbors.lanes(n), sim.neighbors.lanes(n, density=True)
        if sim.boundary is not None:
            sim.boundary.begin_step()
        if self.half:  # the arrays that collect the shares of earlier rows
            self.shares.zero_()
            st.accel.zero_()
            if st.normal is not None:
                st.normal.zero_()
        fluid = st.fields()
        schedule = sim.scheduling_pass() or ()  # the probes' schedule and its threads, run first
        wp.launch(
            density_kernel(self.terms, self.half, density_lanes, bool(schedule)),
            (schedule[1] if schedule else 0) + density_lanes * n,
            inputs=(nbrs, fluid, sim.wall_fields, sim.params, sim.clock, self.shares, *schedule),
            outputs=(st.density, st.pressure),
        )
        if self.terms.surface_tension:
            normals = normals_kernel(self.half, density_lanes)
            wp.launch(normals, density_lanes * n, inputs=(nbrs, fluid, sim.params, st.normal))
        sampling = sim.sampling_pass()  # the probes' sums, as the pass's first threads
        if sampling is None:
            kernel, probes, extra = acceleration_kernel(self.terms, True, self.half, lanes), (), 0
        else:
            sample, view, extra, loads, add_loads = sampling
            kernel = acceleration_kernel(self.terms, True, self.half, lanes, sample, Sampling, loads, add_loads)
            probes = (view, extra)
        wp.launch(
            kernel,
            extra + lanes * n,
            inputs=(nbrs, fluid, sim.wall_fields, sim.params, sim.clock, *probes),
            outputs=(st.accel, sim.stats),
        )

    def correct(self, sim) -> None:
        """Nothing: the EOS pressure was known before the time step."""

    def written_pressure(self, sim) -> wp.array:
        """The EOS pressure of each particle, as the forces used it."""
        return sim.state.pressure

    def report(self) -> dict:
        return {}
