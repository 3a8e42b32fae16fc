"""Accelerations of the fluid particles from their neighbour lists: gravity, the non-pressure terms
(Müller viscosity, Monaghan artificial viscosity, Akinci 2013 surface tension, Akinci 2012 wall
friction) and, for a scheme whose pressure is known before the step (WCSPH), the symmetric
pressure force against fluid and walls in the same pass. A scheme that solves for its pressure
(DFSPH) takes the non-pressure part alone.
"""

from __future__ import annotations

import functools

import warp as wp

from warpsph.core.neighbors import (
    Neighbors,
    fluid_count,
    fluid_neighbor_quad,
    lane_group_sum_vec3,
    neighbours_a_turn,
    row_of_thread,
    separation,
    wall_count,
    wall_pair_state,
)
from warpsph.core.terms import SphParams, Terms, ramped_gravity, record_max
from warpsph.forces.artificial_viscosity_monaghan1992 import artificial_viscosity_acceleration
from warpsph.forces.pressure import pressure_acceleration
from warpsph.forces.surface_tension_akinci2013 import surface_normal_term, surface_tension_acceleration
from warpsph.forces.viscosity_mueller2003 import viscosity_acceleration
from warpsph.kernels import spiky_gradient, viscosity_laplacian
from warpsph.timestep import MAX_ACCEL2


@functools.cache
def normals_kernel(half: bool, lanes: int = 1) -> wp.Kernel:
    """Akinci 2013 eq. 3: n_i = h Σ_j m_j/ρ_j ∇W_ij (points into the fluid, |n| ~ 1 at the surface).

    ``half`` (pairs listed once, threads run in order): ``normal`` starts zeroed and collects the
    shares of earlier rows; each pair adds j's share to row j. ``lanes`` threads share a row
    (:func:`~warpsph.core.neighbors.row_of_thread`)."""
    turn = neighbours_a_turn(half)

    @wp.func
    def normal_shares(nbrs: Neighbors, xi: wp.vec3, rho_i: float, xj: wp.vec3, rho_j: float, params: SphParams):
        """Fluid neighbour j's share of n_i, and i's of n_j (for half lists)."""
        d = separation(nbrs, xi, xj)
        r2 = wp.dot(d, d)
        h, m = params.support_radius, params.mass
        return surface_normal_term(d, r2, h, m, rho_j), surface_normal_term(-d, r2, h, m, rho_i)

    @wp.kernel(enable_backward=False, module="unique")
    def surface_normals(
        nbrs: Neighbors,
        x: wp.array(dtype=wp.vec3),
        density: wp.array(dtype=float),
        params: SphParams,
        normal: wp.array(dtype=wp.vec3),
    ):
        i, lane = row_of_thread(wp.tid(), lanes)
        xi = x[i]
        rho_i = density[i]
        n = wp.vec3(0.0)
        if wp.static(half):
            n = normal[i]
        c = fluid_count(nbrs, i)
        for s in range(lane * turn, c, lanes * turn):  # a turn's neighbours all read before any is used (0 past h)
            j0, j1, j2, j3, w1, w2, w3 = fluid_neighbor_quad(nbrs, i, s, c)
            x0 = x[j0]
            x1 = x[j1]
            rho0 = density[j0]
            rho1 = density[j1]
            x2, x3, rho2, rho3 = x1, x1, rho1, rho1
            if wp.static(turn == 4):
                x2 = x[j2]
                x3 = x[j3]
                rho2 = density[j2]
                rho3 = density[j3]
            n0, back0 = normal_shares(nbrs, xi, rho_i, x0, rho0, params)
            n1, back1 = normal_shares(nbrs, xi, rho_i, x1, rho1, params)
            n += n0 + w1 * n1
            if wp.static(turn == 4):
                n2, back2 = normal_shares(nbrs, xi, rho_i, x2, rho2, params)
                n3, back3 = normal_shares(nbrs, xi, rho_i, x3, rho3, params)
                n += w2 * n2 + w3 * n3
            if wp.static(half):  # (two a turn)
                wp.atomic_add(normal, j0, back0)
                wp.atomic_add(normal, j1, w1 * back1)
        if wp.static(lanes > 1):
            n = lane_group_sum_vec3(n, lanes)
        if lane == 0:
            normal[i] = n

    return surface_normals


@functools.cache
def acceleration_kernel(terms: Terms, with_pressure: bool, half: bool, lanes: int = 1) -> wp.Kernel:
    """a_i = g + (pressure) + (viscosity) + (artificial viscosity) + (surface tension) + (walls), m/s².

    ``half`` (pairs listed once, threads run in order): ``accel`` starts zeroed and collects the
    opposite pair forces of earlier rows (equal masses: a_j −= a_ij, each term is antisymmetric).
    ``lanes`` threads share a row (:func:`~warpsph.core.neighbors.row_of_thread`).

    Wall pressure p_b is Adami 2012 eq. 27, accumulated by the scheme's density pass into
    ``wall_sums`` = (Σ_f (p_f + ρ_f g·r_bf) W_bf, Σ_f W_bf) for the walls fluid touches.
    """
    viscous, artificial, tension, surface_only = (
        terms.viscosity,
        terms.artificial_viscosity,
        terms.surface_tension,
        terms.surface_only,
    )
    boundary, friction = terms.boundary, terms.wall_friction
    # with surface tension's terms, four neighbours a turn cost more registers than they save
    turn = 2 if tension else neighbours_a_turn(half)

    @wp.func
    def pair_acceleration(
        d: wp.vec3, params: SphParams, v_i: wp.vec3, rho_i: float, p_i: float, n_i: wp.vec3, surface_i: bool,
        v_j: wp.vec3, rho_j: float, p_j: float, n_j: wp.vec3,
    ):  # fmt: skip
        """a_ij (m/s²), fluid neighbour j's terms at x_i − x_j = d (m); zero beyond h.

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
                f += pressure_acceleration(params.mass, p_i, rho_i, p_j, rho_j, grad_w)
            if wp.static(viscous):
                lap_w = viscosity_laplacian(r, h)
                f += viscosity_acceleration(params.viscosity, params.mass, rho_i, rho_j, v_i, v_j, lap_w)
            if wp.static(artificial):
                if wp.static(half) or wp.dot(v_i - v_j, d) < 0.0:  # (receding pairs: see the docstring)
                    f += artificial_viscosity_acceleration(
                        params.artificial_viscosity, params.sound_speed, 0.5 * h,
                        params.mass, rho_i, rho_j, d, v_i - v_j, grad_w,
                    )  # fmt: skip
            if wp.static(tension):
                # a pair acts when either particle is at the surface (|n| > l, Wang 2023): the
                # same test from both sides, so the pair forces stay opposite (momentum kept)
                if r2 < h * h and (surface_i or wp.length(n_j) > params.surface_threshold):
                    f += surface_tension_acceleration(
                        params.surface_tension, params.rest_density, params.mass,
                        rho_i, rho_j, d, r, n_i, n_j, h,
                    )  # fmt: skip
        return f

    @wp.func
    def wall_acceleration(
        d: wp.vec3, params: SphParams, v_i: wp.vec3, rho_i: float, p_i: float, psi_b: float, v_b: wp.vec3,
        sums_b: wp.vec2,
    ):  # fmt: skip
        """a_ib (m/s²), wall neighbour b's terms at x_i − x_b = d (m): pressure against its Adami
        2012 pressure, Akinci 2012 friction; zero beyond h (tested as in ``pair_acceleration``)."""
        h = params.support_radius
        r2 = wp.dot(d, d)
        f = wp.vec3(0.0)
        if wp.static(half) or r2 < h * h:
            grad_w = params.gradient_scale * spiky_gradient(d, wp.sqrt(r2), h)
            if wp.static(with_pressure):
                p_b = wp.where(sums_b[1] > 0.0, wp.max(sums_b[0] / sums_b[1], 0.0), 0.0)
                f += pressure_acceleration(psi_b, p_i, rho_i, p_b, params.rest_density, grad_w)
            if wp.static(friction):
                if wp.static(half) or wp.dot(v_i - v_b, d) < 0.0:
                    f += artificial_viscosity_acceleration(
                        params.wall_friction, params.sound_speed, 0.5 * h,
                        psi_b, rho_i, params.rest_density, d, v_i - v_b, grad_w,
                    )  # fmt: skip
        return f

    @wp.func
    def neighbour_state(
        j: int, x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), density: wp.array(dtype=float),
        pressure: wp.array(dtype=float), normal: wp.array(dtype=wp.vec3),
    ):  # fmt: skip
        """What the pair terms read of fluid neighbour j: x (m), v (m/s), ρ (kg/m³), p (Pa; 0
        without pressure) and n (0 without surface tension)."""
        p = float(0.0)
        if wp.static(with_pressure):
            p = pressure[j]
        n = wp.vec3(0.0)
        if wp.static(tension):
            n = normal[j]
        return x[j], v[j], density[j], p, n

    @wp.kernel(enable_backward=False, module="unique")
    def accelerations(
        nbrs: Neighbors,
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        density: wp.array(dtype=float),
        pressure: wp.array(dtype=float),
        normal: wp.array(dtype=wp.vec3),
        wall_x: wp.array(dtype=wp.vec3),
        wall_v: wp.array(dtype=wp.vec3),
        wall_psi: wp.array(dtype=float),
        wall_sums: wp.array(dtype=wp.vec2),
        params: SphParams,
        clock: wp.array(dtype=wp.float64),
        accel: wp.array(dtype=wp.vec3),
        stats: wp.array(dtype=float),
    ):
        i, lane = row_of_thread(wp.tid(), lanes)
        xi = x[i]
        vi = v[i]
        rho_i = density[i]
        p_i = float(0.0)
        if wp.static(with_pressure):
            p_i = pressure[i]
        a = wp.vec3(0.0)
        if lane == 0:
            a = ramped_gravity(params.gravity, params.gravity_ramp_time, float(clock[0]))
        if wp.static(half):
            a += accel[i]
        surface_i = bool(True)
        n_i = wp.vec3(0.0)
        if wp.static(tension):
            n_i = normal[i]
            if wp.static(surface_only):
                surface_i = wp.length(n_i) > params.surface_threshold
        c = fluid_count(nbrs, i)
        for s in range(lane * turn, c, lanes * turn):  # neighbours of a turn all read before any is used
            j0, j1, j2, j3, w1, w2, w3 = fluid_neighbor_quad(nbrs, i, s, c)
            x0, v0, rho0, p0, n0 = neighbour_state(j0, x, v, density, pressure, normal)
            x1, v1, rho1, p1, n1 = neighbour_state(j1, x, v, density, pressure, normal)
            x2, v2, rho2, p2, n2 = x1, v1, rho1, p1, n1
            x3, v3, rho3, p3, n3 = x1, v1, rho1, p1, n1
            if wp.static(turn == 4):
                x2, v2, rho2, p2, n2 = neighbour_state(j2, x, v, density, pressure, normal)
                x3, v3, rho3, p3, n3 = neighbour_state(j3, x, v, density, pressure, normal)
            f0 = pair_acceleration(separation(nbrs, xi, x0), params, vi, rho_i, p_i, n_i, surface_i, v0, rho0, p0, n0)
            f1 = wp.vec3(0.0)
            f2 = wp.vec3(0.0)
            f3 = wp.vec3(0.0)
            if w1 > 0.0:  # not past the row's end (a wasted pair costs a CPU's half lists ~4 %)
                f1 = pair_acceleration(
                    separation(nbrs, xi, x1), params, vi, rho_i, p_i, n_i, surface_i, v1, rho1, p1, n1
                )
            if wp.static(turn == 4):
                if w2 > 0.0:
                    f2 = pair_acceleration(
                        separation(nbrs, xi, x2), params, vi, rho_i, p_i, n_i, surface_i, v2, rho2, p2, n2
                    )
                if w3 > 0.0:
                    f3 = pair_acceleration(
                        separation(nbrs, xi, x3), params, vi, rho_i, p_i, n_i, surface_i, v3, rho3, p3, n3
                    )
            a += (f0 + f1) + (f2 + f3)
            if wp.static(half):  # (two a turn)
                wp.atomic_sub(accel, j0, f0)
                wp.atomic_sub(accel, j1, f1)
        if wp.static(boundary):
            m = wall_count(nbrs, i)
            for s in range(2 * lane, m, 2 * lanes):  # two wall neighbours a turn, read before either is used
                b0, b1, w1, y0, y1, psi0, psi1 = wall_pair_state(nbrs, i, s, m, wall_x, wall_psi)
                u0 = vi
                u1 = vi
                if wp.static(friction):
                    u0 = wall_v[b0]
                    u1 = wall_v[b1]
                sums0 = wp.vec2(0.0)
                sums1 = wp.vec2(0.0)
                if wp.static(with_pressure):
                    sums0 = wall_sums[b0]
                    sums1 = wall_sums[b1]
                a += wall_acceleration(separation(nbrs, xi, y0), params, vi, rho_i, p_i, psi0, u0, sums0)
                a += w1 * wall_acceleration(separation(nbrs, xi, y1), params, vi, rho_i, p_i, psi1, u1, sums1)
        if wp.static(lanes > 1):
            a = lane_group_sum_vec3(a, lanes)
        if lane == 0:
            accel[i] = a
            record_max(stats, MAX_ACCEL2, wp.dot(a, a))

    return accelerations
