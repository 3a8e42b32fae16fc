"""The physics a scene switches on (:class:`Terms`, one set of compiled kernels per distinct value)
and the constants every pass reads (:class:`SphParams`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import warp as wp

from warpsph.config import Scene
from warpsph.kernels import PI, lattice_gradient_moment, lattice_spiky_sum


@wp.struct
class SphParams:
    mass: float  # fluid particle mass m (kg)
    support_radius: float  # h (m)
    gradient_scale: float  # 1 / lattice gradient moment (Bonet & Lok 1999 on the initial lattice)
    rest_density: float  # ρ0 (kg/m³)
    eos_stiffness: float  # Tait B (Pa) or linear k (m²/s²)
    eos_gamma: float  # Tait exponent γ
    viscosity: float  # μ (Pa·s)
    artificial_viscosity: float  # Monaghan α
    wall_friction: float  # Monaghan α against wall particles (Akinci 2012 eq. 11)
    sound_speed: float  # c (m/s)
    surface_tension: float  # Akinci γ
    surface_threshold: float  # l of Wang 2023 (dimensionless)
    gravity: wp.vec3  # g (m/s²)
    gravity_ramp_time: float  # s; 0 = gravity on from the start
    diffusion: float  # δ h c (m²/s) of the density diffusion; 0 = off


@dataclass(frozen=True)
class Terms:
    """The physics a scene switches on; each distinct tuple compiles its own kernels."""

    tait: bool
    clamp_negative_pressure: bool
    viscosity: bool
    artificial_viscosity: bool
    surface_tension: bool
    surface_only: bool
    boundary: str | None  # the walls' boundary model (physics.boundary), None without walls
    wall_friction: bool
    moving_walls: bool
    summation: bool
    periodic: bool
    density_diffusion: str | None = None  # its model (physics.density_diffusion), None: off

    @classmethod
    def from_scene(cls, scene: Scene) -> Terms:
        phys = scene.physics
        st = phys.surface_tension
        walls = scene.container is not None
        return cls(
            tait=phys.eos.type == "tait",
            clamp_negative_pressure=phys.clamp_negative_pressure,
            viscosity=phys.viscosity > 0.0,
            artificial_viscosity=phys.artificial_viscosity > 0.0,
            surface_tension=st is not None and st.coefficient > 0.0,
            surface_only=st is not None and st.surface_only,
            boundary=phys.boundary_model if walls else None,
            wall_friction=walls and phys.wall_friction > 0.0,
            moving_walls=walls and bool(scene.gates),
            summation=phys.density == "summation",
            periodic=bool(scene.periodic),
            density_diffusion=phys.density_diffusion.model if phys.density_diffusion else None,
        )


def sound_speed(scene: Scene) -> float:
    """c (m/s) of the scene's EOS: given for Tait, √k for the linear EOS."""
    eos = scene.physics.eos
    return eos.speed_of_sound if eos.type == "tait" else math.sqrt(eos.stiffness)


def make_params(scene: Scene) -> SphParams:
    phys, spacing = scene.physics, scene.particles.spacing
    h = scene.particles.support_radius
    params = SphParams()
    params.mass = phys.rest_density / lattice_spiky_sum(spacing, h)
    params.support_radius = h
    params.gradient_scale = 1.0 / lattice_gradient_moment(spacing, h)
    params.rest_density = phys.rest_density
    if phys.eos.type == "tait":
        params.eos_stiffness = phys.rest_density * phys.eos.speed_of_sound**2 / phys.eos.gamma
        params.eos_gamma = phys.eos.gamma
    else:
        params.eos_stiffness = phys.eos.stiffness
        params.eos_gamma = 1.0
    params.viscosity = phys.viscosity
    params.artificial_viscosity = phys.artificial_viscosity
    params.wall_friction = phys.wall_friction
    params.sound_speed = sound_speed(scene)
    st = phys.surface_tension
    params.surface_tension = st.coefficient if st else 0.0
    params.surface_threshold = st.surface_threshold if st else 0.0
    params.gravity = wp.vec3(*phys.gravity)
    params.gravity_ramp_time = phys.gravity_ramp_time
    diffusion = phys.density_diffusion
    params.diffusion = diffusion.delta * h * params.sound_speed if diffusion else 0.0
    return params


@wp.func
def ramped_gravity(gravity: wp.vec3, ramp_time: float, t: float):
    """g · ½(sin(π(t/T − ½)) + 1) for t < T (Adami et al. 2012, §6.1): no pressure shock at start."""
    if t >= ramp_time:
        return gravity
    return gravity * (0.5 * (wp.sin(PI * (t / ramp_time - 0.5)) + 1.0))


@wp.func
def record_max(stats: wp.array(dtype=float), slot: int, value: float):
    """stats[slot] = max(stats[slot], value); the plain read first skips most of the atomics, which
    all contend for one address (the stored value only grows, so skipping is safe). For a pass
    whose threads finish at different times (a neighbour loop)."""
    if value > stats[slot]:
        wp.atomic_max(stats, slot, value)


BLOCK = 256  # threads a block (Warp's default block_dim) of the passes that reduce with tiles


def whole_blocks(n: int) -> int:
    """Launch size for ``n`` particles in whole blocks of ``BLOCK`` threads: every thread of a block
    must reach a tile reduction (:func:`record_block_max`), so the threads past ``n`` run and do
    nothing."""
    return -(-n // BLOCK) * BLOCK


@wp.func
def record_block_max(stats: wp.array(dtype=float), slot: int, value: float, i: int):
    """:func:`record_max` of the largest value of thread i's block: a tile maximum over the block,
    then one atomic a block. For a short pass whose threads all reach the atomic at once (the
    integration), where one address would take every thread's compare-and-swap loop in turn
    (``benchmarks/bench_reductions.py``); not in a neighbour loop, where the block would wait for
    its slowest thread. Every thread of the block must call it (launch over
    :func:`whole_blocks`, a thread past the count passing 0); on the CPU a block is one thread."""
    block = wp.tile_max(wp.tile(value))
    if i % wp.block_dim() == 0:
        record_max(stats, slot, block[0])
