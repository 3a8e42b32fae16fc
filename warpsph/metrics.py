"""Accuracy metrics computed from a run's frames, each against experiment or an analytic solution."""

from __future__ import annotations

import math

import numpy as np

from warpsph.config import Scene
from warpsph.reference import FRONTS

FRONT_RANGE = (1.5, 3.5)  # Z over which the front-timing error is taken


def dam_break_front(frames: list[dict], scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Surge front (T = t√(2g/a), Z = x_front/a) of a dam break whose first fluid block is the column.

    x_front is the leading particle's centre plus half a spacing (the particle's extent), measured
    from the column's back wall.
    """
    block = scene.fluid_blocks[0]
    a = block.max[0] - block.min[0]
    g = abs(scene.physics.gravity[1])
    times, fronts = [], []
    for frame in frames:
        x = frame["position"][:, 0]
        times.append(float(frame["time"]) * math.sqrt(2 * g / a))
        fronts.append((x.max() + 0.5 * scene.particles.spacing - block.min[0]) / a)
    return np.array(times), np.array(fronts)


def front_time_error(times: np.ndarray, fronts: np.ndarray, reference: str = "martin_moyce") -> float:
    """RMS over Z ∈ [1.5, 3.5] of (T_sim(Z) − T_ref(Z)) / T_ref(Z): when the front reaches Z."""
    ref = FRONTS[reference]
    z = np.linspace(*FRONT_RANGE, 21)
    reached = np.maximum.accumulate(fronts)  # the front position as a monotone function of time
    if reached[-1] < FRONT_RANGE[1]:
        return math.inf  # the run ended before the front got there
    t_sim = np.interp(z, reached, times)
    t_ref = np.interp(z, ref[:, 1], ref[:, 0])
    return float(np.sqrt(np.mean(((t_sim - t_ref) / t_ref) ** 2)))


def hydrostatic_error(frame: dict, scene: Scene) -> dict[str, float]:
    """Pressure against ρ0 g depth in the interior (L2 and L∞, relative to ρ0 g H) and density error.

    Interior: more than one support radius below the free surface, and not in the particle layer
    touching a wall.
    """
    x, p, rho = frame["position"], frame["pressure"], frame["density"]
    rho0, g = scene.physics.rest_density, abs(scene.physics.gravity[1])
    h = scene.particles.support_radius
    surface = x[:, 1].max() + 0.5 * scene.particles.spacing
    lo, hi = x.min(axis=0), x.max(axis=0)
    margin = 0.75 * scene.particles.spacing
    interior = (x[:, 1] < surface - h) & np.all((x >= lo + margin) & (x <= hi - margin), axis=1)
    exact = rho0 * g * (surface - x[interior, 1])
    scale = rho0 * g * surface
    diff = (p[interior] - exact) / scale
    return {
        "pressure_l2": float(np.sqrt(np.mean(diff**2))),
        "pressure_linf": float(np.abs(diff).max()),
        "density_error": float(np.abs(rho[interior] / rho0 - 1).mean()),
    }


def fibonacci_directions(count: int = 64) -> np.ndarray:
    """Nearly uniform unit vectors (count, 3) on the sphere."""
    k = np.arange(count) + 0.5
    polar = np.arccos(1 - 2 * k / count)
    azimuth = math.pi * (1 + 5**0.5) * k
    return np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], 1)


def asphericity(frame: dict, spacing: float) -> float:
    """Coefficient of variation of the surface radius: the outermost particle's distance from the
    centre in each of 64 direction cones (0 for a sphere, about 0.13 for a cube)."""
    d = frame["position"] - frame["position"].mean(axis=0)
    r = np.linalg.norm(d, axis=1)
    cone = np.argmax((d / np.maximum(r, 1e-12)[:, None]) @ fibonacci_directions().T, axis=1)
    surface = np.array([r[cone == k].max() for k in np.unique(cone)])
    return float(surface.std() / surface.mean())


def droplet_metrics(frames: list[dict], scene: Scene) -> dict[str, float]:
    """Asphericity at the end and the centre-of-mass drift over the run (m)."""
    com = [f["position"].mean(axis=0) for f in frames]
    return {
        "asphericity_initial": asphericity(frames[0], scene.particles.spacing),
        "asphericity": asphericity(frames[-1], scene.particles.spacing),
        "com_drift_m": float(np.linalg.norm(com[-1] - com[0])),
    }
