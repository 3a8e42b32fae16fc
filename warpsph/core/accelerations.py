"""Accelerations of the fluid particles from their neighbour lists: gravity, the non-pressure terms
(Müller viscosity, Monaghan artificial viscosity, Akinci 2013 surface tension, Akinci 2012 wall
friction) and, for a scheme whose pressure is known before the step (WCSPH), the symmetric
pressure force against fluid and walls in the same pass. A scheme that solves for its pressure
(DFSPH) takes the non-pressure part alone.
"""

import functools

import warp as wp

from warpsph import registry
from warpsph.core.neighbors import Neighbors, lane_group_sum_vec3, neighbours_a_turn, row_of_thread
from warpsph.core.pairs import (
    FluidFields,
    FluidPoint,
    WallFields,
    WallPoint,
    fluid_gather,
    fluid_sum,
    wall_gather,
    wall_sum,
)
from warpsph.core.terms import SphParams, Terms, ramped_gravity, record_max
from warpsph.forces.artificial_viscosity_monaghan1992 import artificial_viscosity_acceleration
from warpsph.forces.pressure import pressure_acceleration
from warpsph.forces.surface_tension_akinci2013 import surface_normal_term, surface_tension_acceleration
from warpsph.forces.viscosity_mueller2003 import viscosity_acceleration
from warpsph.kernels import spiky_gradient, viscosity_laplacian
from warpsph.timestep import MAX_ACCEL2


@wp.func
def normal_shares(d: wp.vec3, own: FluidPoint, other: FluidPoint, params: SphParams):
    """Fluid neighbour j's share of n_i, and i's of n_j (for half lists), d = x_i − x_j (m)."""
    r2 = wp.dot(d, d)
    h, m = params.support_radius, params.mass
    return surface_normal_term(d, r2, h, m, other.density), surface_normal_term(-d, r2, h, m, own.density)


@functools.cache
def normals_kernel(half: bool, lanes: int = 1) -> wp.Kernel:
    """Akinci 2013 eq. 3: n_i = h Σ_j m_j/ρ_j ∇W_ij (points into the fluid, |n| ~ 1 at the surface).

    ``half`` (pairs listed once, threads run in order): ``normal`` starts zeroed and collects the
    shares of earlier rows. ``lanes`` threads share a row (:func:`~warpsph.core.neighbors.row_of_thread`)."""
    gather = fluid_gather("density")
    over_fluid = fluid_sum(gather, normal_shares, half, lanes, neighbours_a_turn(half))

    @wp.kernel(enable_backward=False, module="unique")
    def surface_normals(nbrs: Neighbors, fluid: FluidFields, params: SphParams, normal: wp.array(dtype=wp.vec3)):
        i, lane = row_of_thread(wp.tid(), lanes)
        n = wp.vec3(0.0)
        if wp.static(half):
            n = normal[i]
        n = over_fluid(nbrs, i, lane, wp.static(gather)(fluid, i), fluid, params, n, wp.vec3(0.0), normal)
        if wp.static(lanes > 1):
            n = lane_group_sum_vec3(n, lanes)
        if lane == 0:
            normal[i] = n

    return surface_normals


def wall_reads(terms: Terms, with_pressure: bool) -> tuple[str, ...]:
    """What :func:`wall_term` reads of a wall particle besides x."""
    return ("psi",) + (("v",) if terms.wall_friction else ()) + (("sums",) if with_pressure else ())


@functools.cache
def wall_term(terms: Terms, with_pressure: bool, half: bool) -> wp.Function:
    """The pair term of a wall particle: ``(d, own, wall, params) → (a_ib, a_ib)`` (m/s²) at
    x_i − x_b = d (m): pressure against the pressure the boundary model gives it, Akinci 2012
    friction; zero beyond h (a GPU skips the pairs beyond h, the CPU, ``half``, computes their zeros)."""
    model = registry.boundary(terms.boundary)
    friction = terms.wall_friction

    @wp.func
    def wall_acceleration(d: wp.vec3, own: FluidPoint, wall: WallPoint, params: SphParams):
        h = params.support_radius
        r2 = wp.dot(d, d)
        f = wp.vec3(0.0)
        if wp.static(half) or r2 < h * h:
            grad_w = params.gradient_scale * spiky_gradient(d, wp.sqrt(r2), h)
            if wp.static(with_pressure):
                p_b, rho_b = wp.static(model.wall_pressure)(wall, own, params)
                f += pressure_acceleration(wall.psi, own.pressure, own.density, p_b, rho_b, grad_w)
            if wp.static(friction):
                if wp.static(half) or wp.dot(own.v - wall.v, d) < 0.0:
                    f += artificial_viscosity_acceleration(
                        params.wall_friction, params.sound_speed, 0.5 * h,
                        wall.psi, own.density, params.rest_density, d, own.v - wall.v, grad_w,
                    )  # fmt: skip
        return f, f

    return wall_acceleration


@functools.cache
def acceleration_kernel(
    terms: Terms, with_pressure: bool, half: bool, lanes: int = 1, sample: wp.Function | None = None,
    sampling_type: type | None = None, loads: int = 0, add_loads: wp.Function | None = None,
) -> wp.Kernel:  # fmt: skip
    """a_i = g + (pressure) + (viscosity) + (artificial viscosity) + (surface tension) + (walls), m/s².

    ``half`` (pairs listed once, threads run in order): ``accel`` starts zeroed and collects the
    opposite pair forces of earlier rows (equal masses: a_j −= a_ij, each term is antisymmetric).
    ``lanes`` threads share a row (:func:`~warpsph.core.neighbors.row_of_thread`).

    The walls push with the pressure the boundary model gives them (``physics.boundary``), and rub
    with Akinci 2012's friction.

    With ``sample`` (the probes' sums, :func:`warpsph.core.probes.sampling_func`, whose arrays are a
    ``sampling_type``), the pass's first ``probe_threads`` threads run them on the state it reads:
    dispatched first, their blocks run beside the rows' rather than after them, and need no
    launch of their own (docs/benchmarks.md). With ``loads`` (at most 8), the row's wall loop also
    sums, for each load l, the wall terms of the wall particles whose bit l is set (``walls.loads``),
    which ``add_loads(i, x_i, parts, probes)`` adds to the probes' loads; the acceleration itself is
    summed as without, in the same order.
    """
    viscous, artificial, tension, surface_only = (
        terms.viscosity,
        terms.artificial_viscosity,
        terms.surface_tension,
        terms.surface_only,
    )
    model = registry.boundary(terms.boundary) if terms.boundary else None
    # with surface tension's terms, four neighbours a turn cost more registers than they save
    turn = 2 if tension else neighbours_a_turn(half)
    reads = ("v", "density") + (("pressure",) if with_pressure else ()) + (("normal",) if tension else ())
    gather = fluid_gather(*reads)

    @wp.func
    def pair_acceleration(d: wp.vec3, own: FluidPoint, other: FluidPoint, params: SphParams):
        """a_ij (m/s²), and its opposite for row j, of fluid neighbour j's terms at x_i − x_j = d (m);
        zero beyond h.

        A GPU skips the pairs beyond h, and the receding pairs' artificial viscosity; the CPU
        (``half``) computes their zeros (the kernels vanish beyond h, Π_ij for v_ij·r_ij ≥ 0)
        rather than mispredict either test; on a GPU computing the receding pairs' zeros costs more
        than the test (docs/benchmarks.md). Surface tension, whose curvature term does not vanish
        beyond h, tests r < h on both."""
        h = params.support_radius
        r2 = wp.dot(d, d)
        f = wp.vec3(0.0)
        if wp.static(half) or r2 < h * h:
            r = wp.sqrt(r2)
            grad_w = params.gradient_scale * spiky_gradient(d, r, h)
            if wp.static(with_pressure):
                f += pressure_acceleration(
                    params.mass, own.pressure, own.density, other.pressure, other.density, grad_w
                )
            if wp.static(viscous):
                lap_w = viscosity_laplacian(r, h)
                f += viscosity_acceleration(
                    params.viscosity, params.mass, own.density, other.density, own.v, other.v, lap_w
                )
            if wp.static(artificial):
                if wp.static(half) or wp.dot(own.v - other.v, d) < 0.0:  # (receding pairs: see the docstring)
                    f += artificial_viscosity_acceleration(
                        params.artificial_viscosity, params.sound_speed, 0.5 * h,
                        params.mass, own.density, other.density, d, own.v - other.v, grad_w,
                    )  # fmt: skip
            if wp.static(tension):
                # a pair acts when either particle is at the surface (|n| > l, Wang 2023): the
                # same test from both sides, so the pair forces stay opposite (momentum kept)
                if r2 < h * h and (own.at_surface or wp.length(other.normal) > params.surface_threshold):
                    f += surface_tension_acceleration(
                        params.surface_tension, params.rest_density, params.mass,
                        own.density, other.density, d, r, own.normal, other.normal, h,
                    )  # fmt: skip
        return f, -f

    over_fluid = fluid_sum(gather, pair_acceleration, half, lanes, turn, skip_past_end=True)
    over_walls = None
    parts_type = wp.types.matrix(shape=(loads + 1, 3), dtype=float)  # a_i, then each load's wall terms
    if model is not None and loads:
        term = wall_term(terms, with_pressure, half)

        @wp.func
        def split_wall_term(d: wp.vec3, own: FluidPoint, wall: WallPoint, params: SphParams):
            """The wall term in row 0, and in row 1 + l where the wall particle is in load l."""
            a, _ = wp.static(term)(d, own, wall, params)
            m = parts_type()
            for c in range(3):
                m[0, c] = a[c]
            for load in range(wp.static(loads)):
                if (wall.loads >> load) & 1 != 0:
                    for c in range(3):
                        m[1 + load, c] = a[c]
            return m, m

        over_walls = wall_sum(wall_gather(*wall_reads(terms, with_pressure), "loads"), split_wall_term, half, lanes)
    elif model is not None:
        over_walls = wall_sum(
            wall_gather(*wall_reads(terms, with_pressure)), wall_term(terms, with_pressure, half), half, lanes
        )

    @wp.func
    def row_acceleration(
        t: int,
        nbrs: Neighbors,
        fluid: FluidFields,
        walls: WallFields,
        params: SphParams,
        clock: wp.array(dtype=wp.float64),
        accel: wp.array(dtype=wp.vec3),
        stats: wp.array(dtype=float),
    ):
        i, lane = row_of_thread(t, lanes)
        own = wp.static(gather)(fluid, i)
        a = wp.vec3(0.0)
        if lane == 0:
            a = ramped_gravity(params.gravity, params.gravity_ramp_time, float(clock[0]))
        if wp.static(half):
            a += accel[i]
        own.at_surface = True
        if wp.static(tension and surface_only):
            own.at_surface = wp.length(own.normal) > params.surface_threshold
        a = over_fluid(nbrs, i, lane, own, fluid, params, a, wp.vec3(0.0), accel)
        parts = parts_type()
        if wp.static(model is not None and loads > 0):
            for c in range(3):
                parts[0, c] = a[c]  # the acceleration's sum runs on in row 0, as it would alone
            parts = wp.static(over_walls)(nbrs, i, lane, own, walls, params, parts, parts_type(), accel)
            a = wp.vec3(parts[0, 0], parts[0, 1], parts[0, 2])
        elif wp.static(model is not None):
            a = wp.static(over_walls)(nbrs, i, lane, own, walls, params, a, wp.vec3(0.0), accel)
        if wp.static(lanes > 1):
            a = lane_group_sum_vec3(a, lanes)
            if wp.static(loads > 0):
                for load in range(wp.static(loads)):
                    f = lane_group_sum_vec3(wp.vec3(parts[1 + load, 0], parts[1 + load, 1], parts[1 + load, 2]), lanes)
                    for c in range(3):
                        parts[1 + load, c] = f[c]
        if lane == 0:
            accel[i] = a
            record_max(stats, MAX_ACCEL2, wp.dot(a, a))
        return i, lane, own.x, parts

    if sample is None:

        @wp.kernel(enable_backward=False, module="unique")
        def accelerations(
            nbrs: Neighbors,
            fluid: FluidFields,
            walls: WallFields,
            params: SphParams,
            clock: wp.array(dtype=wp.float64),
            accel: wp.array(dtype=wp.vec3),
            stats: wp.array(dtype=float),
        ):
            row_acceleration(wp.tid(), nbrs, fluid, walls, params, clock, accel, stats)

        return accelerations

    @wp.kernel(enable_backward=False, module="unique")
    def sampled_accelerations(
        nbrs: Neighbors,
        fluid: FluidFields,
        walls: WallFields,
        params: SphParams,
        clock: wp.array(dtype=wp.float64),
        probes: sampling_type,
        probe_threads: int,
        accel: wp.array(dtype=wp.vec3),
        stats: wp.array(dtype=float),
    ):
        t = wp.tid()
        if t < probe_threads:
            wp.static(sample)(t, nbrs, fluid, walls, params, probes)
            return
        i, lane, x, parts = row_acceleration(t - probe_threads, nbrs, fluid, walls, params, clock, accel, stats)
        if wp.static(loads > 0):
            if lane == 0:
                wp.static(add_loads)(i, x, parts, probes)

    return sampled_accelerations
