"""Adaptive time step, chosen on the device each substep.

Δt = min(λ Δx/(c + |v|max)  (CFL, Monaghan 1992 §10 with the particle spacing as length; c = 0
                             for DFSPH, whose pressure is solved: Bender & Koschier 2017 §5),
         0.25 √(h_s/|a|max)  (force limit, Monaghan 1992),
         0.125 ρ0 h_s²/μ     (viscous diffusion limit, Morris et al. 1997 eq. 14 with ν = μ/ρ0),
         0.25 √(h_s/a_γ)     (surface-tension limit: Monaghan's force limit for the largest
                              acceleration Akinci 2013's two terms can give, a_γ = γ (2 + ρ0 ∫|C| dV)),
         max_dt, time left to the next output frame),
with h_s = h/2 the smoothing length. A fixed ``time.dt`` replaces the first five. The surface-tension
limit takes the place of Brackbill et al. 1992's capillary limit √(ρ Δx³/2πσ), which needs a surface
tension σ in N/m that Akinci's γ is not.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from warpsph.config import Scene
from warpsph.kernels import cohesion_volume_integral

MAX_SPEED2 = wp.constant(0)  # stats[0]: max |v|² (m²/s²) written by the integrator
MAX_ACCEL2 = wp.constant(1)  # stats[1]: max |a|² (m²/s⁴) written by the acceleration pass


@wp.struct
class TimeStepLimits:
    cfl: float
    spacing: float  # Δx (m)
    smoothing_length: float  # h_s = h/2 (m)
    sound_speed: float  # c (m/s)
    kinematic_viscosity: float  # ν = μ/ρ0 (m²/s)
    surface_tension_accel: float  # a_γ, the largest surface-tension acceleration (m/s²); 0 = none
    max_dt: float  # s
    fixed_dt: float  # s; 0 = adaptive

    @staticmethod
    def from_scene(scene: Scene, sound_speed: float) -> TimeStepLimits:
        limits = TimeStepLimits()
        limits.cfl = scene.time.cfl
        limits.spacing = scene.particles.spacing
        limits.smoothing_length = 0.5 * scene.particles.support_radius
        limits.sound_speed = sound_speed
        limits.kinematic_viscosity = scene.physics.viscosity / scene.physics.rest_density
        tension = scene.physics.surface_tension
        gamma = tension.coefficient if tension is not None else 0.0
        # |n_i − n_j| ≤ 2 for the curvature term; Σ_j m_j |C(r_ij)| ≤ ρ0 ∫|C| dV for cohesion
        limits.surface_tension_accel = gamma * (2.0 + scene.physics.rest_density * cohesion_volume_integral())
        limits.max_dt = scene.time.max_dt
        limits.fixed_dt = scene.time.dt or 0.0
        return limits


@wp.func
def stable_time_step(max_speed: float, max_accel: float, limits: TimeStepLimits):
    """The smallest of the CFL, force, viscous and surface-tension limits and max_dt (s)."""
    dt = limits.max_dt
    if limits.sound_speed + max_speed > 0.0:
        dt = limits.cfl * limits.spacing / (limits.sound_speed + max_speed)
    if max_accel > 0.0:
        dt = wp.min(dt, 0.25 * wp.sqrt(limits.smoothing_length / max_accel))
    if limits.kinematic_viscosity > 0.0:
        dt = wp.min(dt, 0.125 * limits.smoothing_length * limits.smoothing_length / limits.kinematic_viscosity)
    if limits.surface_tension_accel > 0.0:
        dt = wp.min(dt, 0.25 * wp.sqrt(limits.smoothing_length / limits.surface_tension_accel))
    return wp.min(dt, limits.max_dt)


@wp.func
def advance_clock(
    stats: wp.array(dtype=float),
    clock: wp.array(dtype=wp.float64),
    limits: TimeStepLimits,
):
    """clock = (t, Δt, t_end, stable Δt): sets Δt for this substep so that t does not pass t_end (read from the
    device, so a captured chunk of substeps serves every frame; the last two substeps of a frame
    share what is left rather than leave a sliver, which DFSPH's solve would meet with a pressure
    ∝ 1/Δt), advances t, and clears the max reductions."""
    frame_end = clock[2]
    dt = limits.fixed_dt
    if dt <= 0.0:
        dt = stable_time_step(wp.sqrt(stats[MAX_SPEED2]), wp.sqrt(stats[MAX_ACCEL2]), limits)
    clock[3] = wp.float64(dt)
    t = clock[0]
    left = float(frame_end - t)
    if dt >= left:
        # the last substep of the frame lands exactly on the frame time
        dt = wp.max(left, 0.0)
        t = wp.max(frame_end, t)
    else:
        if dt < left and left < 2.0 * dt:
            dt = 0.5 * left  # two half steps rather than a full one and a sliver
        t = t + wp.float64(dt)
    clock[0] = t
    clock[1] = wp.float64(dt)
    stats[MAX_SPEED2] = 0.0
    stats[MAX_ACCEL2] = 0.0


@wp.kernel(enable_backward=False)
def choose_time_step(
    stats: wp.array(dtype=float),
    clock: wp.array(dtype=wp.float64),
    limits: TimeStepLimits,
):
    """After the accelerations: :func:`advance_clock`."""
    advance_clock(stats, clock, limits)


@wp.kernel(enable_backward=False)
def _stable_step(speed: float, accel: float, limits: TimeStepLimits, dt: wp.array(dtype=float)):
    dt[0] = stable_time_step(speed, accel, limits)


def stable_limit(scene: Scene, sound_speed: float, speed: float = 0.0, accel: float = 0.0) -> float:
    """The adaptive step (s) :func:`stable_time_step` gives for the fastest particle's ``speed``
    (m/s) and the largest acceleration ``accel`` (m/s²), computed as the device does (float32)."""
    limits = TimeStepLimits.from_scene(scene, sound_speed)
    limits.fixed_dt = 0.0
    out = wp.zeros(1, dtype=float, device="cpu")
    wp.launch(_stable_step, 1, inputs=(speed, accel, limits, out), device="cpu")
    return float(out.numpy()[0])


def longest_step(scene: Scene, sound_speed: float) -> float:
    """The longest step (s) the scene can take: its fixed ``time.dt``, else the adaptive limit of
    a fluid at rest (a flow only shortens it)."""
    return scene.time.dt if scene.time.dt is not None else stable_limit(scene, sound_speed)


def time_step_warnings(solver) -> list[str]:
    """A fixed ``time.dt`` is honoured, but said to be unsafe when it exceeds the adaptive limits
    for the initial state (speed of the fastest particle or emitter, gravity as acceleration)."""
    fixed = solver.scene.time.dt
    if not fixed:
        return []
    speed = float(np.sqrt(solver.stats.numpy()[0]))
    accel = float(np.linalg.norm(solver.scene.physics.gravity))
    limit = stable_limit(solver.scene, solver.limits.sound_speed, speed, accel)
    if fixed <= limit * (1.0 + 1e-5):  # float32 limit against a float64 setting
        return []
    c = solver.limits.sound_speed
    bound = f"c = {c:g} m/s" if c > 0.0 else "the flow's speed, the force limit and time.max_dt"
    return [
        f"time.dt = {fixed:g} s is {fixed / limit:.3g}× the stable limit {limit:.3g} s (CFL {solver.scene.time.cfl}, "
        f"{bound}); the run may diverge: set time.dt ≤ {limit:.3g} or remove it"
    ]
