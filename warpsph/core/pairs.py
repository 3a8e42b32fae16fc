"""The neighbour loop, written once: every pass sums a pair term over a particle's fluid
neighbours (:func:`fluid_sum`) and wall neighbours (:func:`wall_sum`), so a new term is a
``wp.func`` of one pair, not a new loop.

A pass names what it reads of a neighbour (:func:`fluid_gather`, :func:`wall_gather`: one
:class:`FluidPoint` or :class:`WallPoint` from the arrays of :class:`FluidFields` or
:class:`WallFields`) and its pair term ``pair(d, own, other, params) -> (share_i, share_j)``, with
d = x_i − x_j (m, minimum image) and ``own`` the particle's own point. The loop reads every
neighbour of a turn before it uses any (a thread's loads in flight, docs/benchmarks.md), adds
``share_i`` to the row's total, and with lists of each fluid pair once (``half``, the CPU's) adds
``share_j`` to the later row j in ``back``, which has not run yet: Warp's CPU back end runs a
kernel's threads one after the other, in order, which is why half lists exist only there
(:class:`~warpsph.core.neighbors.NeighborSearch`). A wall loop may instead deposit ``share_j``
into the wall particle (``scatter``; Adami 2012's pressure gathers so).
"""

from __future__ import annotations

import functools
from typing import Any

import warp as wp

from warpsph.core.neighbors import (
    Neighbors,
    fluid_count,
    fluid_neighbor_quad,
    separation,
    wall_count,
    wall_neighbor_pair,
)
from warpsph.core.terms import SphParams


@wp.struct
class FluidFields:
    """The per-particle arrays a pass may read of fluid particles; those it does not read may be
    left unset."""

    x: wp.array(dtype=wp.vec3)  # m
    v: wp.array(dtype=wp.vec3)  # m/s
    accel: wp.array(dtype=wp.vec3)  # m/s²
    density: wp.array(dtype=float)  # kg/m³
    pressure: wp.array(dtype=float)  # Pa
    normal: wp.array(dtype=wp.vec3)  # Akinci 2013 n (dimensionless)
    kappa: wp.array(dtype=float)  # a solve's κ (DFSPH: p/ρ² units, or its increment)
    ahead: float  # s: a pass that reads ``accel`` reads v + ahead·a (a predicted velocity)


@wp.struct
class FluidPoint:
    """What a pass read of one fluid particle (zero where it read nothing), and for its own
    particle what it knows besides: whether it is at the surface, the body acceleration it feels."""

    x: wp.vec3
    v: wp.vec3
    density: float
    pressure: float
    normal: wp.vec3
    kappa: float
    at_surface: bool
    body: wp.vec3  # m/s², the (ramped) gravity


WallSums = wp.types.vector(length=2, dtype=wp.int64)
"""A boundary model's sums of a wall particle in fixed point (integers of a scale the model sets):
integer additions give the same bits in any order, so the fluid's shares, added atomically by GPU
threads in an order the GPU does not fix, leave the same sums run to run."""


@wp.struct
class WallFields:
    """The wall particles' arrays: x (m), v (m/s, gates), Ψ (kg), and the boundary model's per-wall
    sums (e.g. Adami 2012's extrapolated pressure; one placeholder row where it keeps none)."""

    x: wp.array(dtype=wp.vec3)
    v: wp.array(dtype=wp.vec3)
    psi: wp.array(dtype=float)
    sums: wp.array(dtype=WallSums)
    loads: wp.array(dtype=int)  # the probes' loads each wall particle is in, a bit a load (one placeholder row without)


@wp.struct
class WallPoint:
    x: wp.vec3
    v: wp.vec3
    psi: float
    sums: WallSums
    loads: int


FLUID_READS = ("v", "accel", "density", "pressure", "normal", "kappa")
WALL_READS = ("psi", "v", "sums", "loads")


@functools.cache
def fluid_gather(*reads: str) -> wp.Function:
    """gather(fields, j) → the :class:`FluidPoint` of particle j: x, and the fields of ``reads``
    (``accel`` only beside ``v``, which it turns into v + ahead·a)."""
    assert set(reads) <= set(FLUID_READS) and ("accel" not in reads or "v" in reads), reads
    v, accel, density, pressure, normal, kappa = (name in reads for name in FLUID_READS)

    @wp.func
    def gather(fields: FluidFields, j: int):
        p = FluidPoint()
        p.x = fields.x[j]
        if wp.static(v):
            p.v = fields.v[j]
            if wp.static(accel):
                p.v = fields.v[j] + fields.ahead * fields.accel[j]
        if wp.static(density):
            p.density = fields.density[j]
        if wp.static(pressure):
            p.pressure = fields.pressure[j]
        if wp.static(normal):
            p.normal = fields.normal[j]
        if wp.static(kappa):
            p.kappa = fields.kappa[j]
        return p

    return gather


@functools.cache
def wall_gather(*reads: str) -> wp.Function:
    """gather(walls, b) → the :class:`WallPoint` of wall particle b: x, and those of ``reads``."""
    assert set(reads) <= set(WALL_READS), reads
    psi, v, sums, loads = (name in reads for name in WALL_READS)

    @wp.func
    def gather(walls: WallFields, b: int):
        p = WallPoint()
        p.x = walls.x[b]
        if wp.static(psi):
            p.psi = walls.psi[b]
        if wp.static(v):
            p.v = walls.v[b]
        if wp.static(sums):
            p.sums = walls.sums[b]
        if wp.static(loads):
            p.loads = walls.loads[b]
        return p

    return gather


@functools.cache
def fluid_sum(
    gather: wp.Function, pair: wp.Function, half: bool, lanes: int = 1, turn: int = 2, in_order: bool = False,
    skip_past_end: bool = False,
) -> wp.Function:  # fmt: skip
    """sum(nbrs, i, lane, own, fields, params, total, zero, back) → ``total`` plus ``pair``'s
    ``share_i`` over row i's fluid neighbours (lane ``lane`` of ``lanes`` takes every lanes-th turn
    of ``turn`` neighbours; the caller sums the lanes); ``zero`` is of the shares' type. A turn's
    shares are added together, then to the total, or one by one in neighbour order (``in_order``).
    ``half``: ``share_j`` goes to ``back[j]``.

    The neighbours a turn reads past the row's end are weighed by 0, or, ``skip_past_end``, not
    computed: for a costly pair term the branch is cheaper (a wasted pair costs a CPU's half lists
    of accelerations ~4 %), for a cheap one it costs a GPU registers (the density pass: 47 instead
    of 40 on sm_90)."""
    assert turn in (2, 4)
    assert not half or (lanes == 1 and turn == 2), "half lists: one thread a row, two neighbours a turn"

    @wp.func
    def over_fluid(
        nbrs: Neighbors, i: int, lane: int, own: FluidPoint, fields: FluidFields, params: SphParams,
        total: Any, zero: Any, back: Any,
    ):  # fmt: skip
        out = total
        c = fluid_count(nbrs, i)
        for s in range(lane * turn, c, lanes * turn):
            j0, j1, j2, j3, w1, w2, w3 = fluid_neighbor_quad(nbrs, i, s, c)
            p0 = wp.static(gather)(fields, j0)
            p1 = wp.static(gather)(fields, j1)
            p2 = p1
            p3 = p1
            if wp.static(turn == 4):
                p2 = wp.static(gather)(fields, j2)
                p3 = wp.static(gather)(fields, j3)
            s0, b0 = wp.static(pair)(separation(nbrs, own.x, p0.x), own, p0, params)
            s1, b1, s2, s3 = zero, zero, zero, zero
            if wp.static(skip_past_end):  # a branch round each pair past the first
                if w1 > 0.0:
                    s1, b1 = wp.static(pair)(separation(nbrs, own.x, p1.x), own, p1, params)
                if wp.static(turn == 4):
                    if w2 > 0.0:
                        s2, _ = wp.static(pair)(separation(nbrs, own.x, p2.x), own, p2, params)
                    if w3 > 0.0:
                        s3, _ = wp.static(pair)(separation(nbrs, own.x, p3.x), own, p3, params)
            else:  # every pair computed, those past the end weighed by 0
                s1, b1 = wp.static(pair)(separation(nbrs, own.x, p1.x), own, p1, params)
                s1 = w1 * s1
                b1 = w1 * b1
                if wp.static(turn == 4):
                    s2, _ = wp.static(pair)(separation(nbrs, own.x, p2.x), own, p2, params)
                    s3, _ = wp.static(pair)(separation(nbrs, own.x, p3.x), own, p3, params)
                    s2 = w2 * s2
                    s3 = w3 * s3
            if wp.static(in_order):
                out = out + s0
                out = out + s1
                if wp.static(turn == 4):
                    out = out + s2
                    out = out + s3
            elif wp.static(turn == 4):
                out = out + ((s0 + s1) + (s2 + s3))
            else:
                out = out + (s0 + s1)
            if wp.static(half):
                wp.atomic_add(back, j0, b0)
                wp.atomic_add(back, j1, b1)
        return out

    return over_fluid


@functools.cache
def wall_sum(gather: wp.Function, pair: wp.Function, half: bool, lanes: int = 1, scatter: bool = False) -> wp.Function:
    """sum(nbrs, i, lane, own, walls, params, total, zero, back) → ``total`` plus ``pair``'s
    ``share_i`` over row i's wall neighbours, two a turn, added one by one in neighbour order.
    ``scatter``: ``share_j`` goes to ``back[b]`` of each wall particle b; a GPU skips the
    atomics of those beyond h (every pair term is 0 there), the CPU adds their zeros rather than
    take a branch it mispredicts."""

    @wp.func
    def over_walls(
        nbrs: Neighbors, i: int, lane: int, own: FluidPoint, walls: WallFields, params: SphParams,
        total: Any, zero: Any, back: Any,
    ):  # fmt: skip
        out = total
        h = params.support_radius
        m = wall_count(nbrs, i)
        for s in range(2 * lane, m, 2 * lanes):  # two wall neighbours a turn, read before either is used
            b0, b1, w1 = wall_neighbor_pair(nbrs, i, s, m)
            q0 = wp.static(gather)(walls, b0)
            q1 = wp.static(gather)(walls, b1)
            d0 = separation(nbrs, own.x, q0.x)
            d1 = separation(nbrs, own.x, q1.x)
            s0, t0 = wp.static(pair)(d0, own, q0, params)
            s1, t1 = zero, zero
            if w1 > 0.0:
                s1, t1 = wp.static(pair)(d1, own, q1, params)
            out = out + s0
            out = out + s1
            if wp.static(scatter):
                if wp.static(half) or wp.dot(d0, d0) < h * h:
                    wp.atomic_add(back, b0, t0)
                if wp.static(half) or (w1 > 0.0 and wp.dot(d1, d1) < h * h):
                    wp.atomic_add(back, b1, t1)
        return out

    return over_walls
