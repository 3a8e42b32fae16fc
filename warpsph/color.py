"""The paper's particle colouring (Wang 2023, Algorithm 1), made precise here.

Texture space (x, y) is the particle's velocity (v_x, v_y), or its position relative to a centre,
projected on the x–y plane. Hue H = (atan2(y, x) + π)/(2π) · 6 ∈ [0, 6], saturation
S = min((|(x, y)|/scale)^e, 1) with e = 2 in the paper, value V = 1, then HSV → RGB with the
standard sectors (Smith 1978; the paper's code swaps sectors 0, 2 and 4).
"""

import functools

import numpy as np
import warp as wp
from pydantic import TypeAdapter

from warpsph.config import Color, Container, Scene
from warpsph.kernels import PI
from warpsph.shapes import ContainerGeometry


@wp.func
def hsv_to_rgb(hue6: float, saturation: float, value: float):
    """Smith 1978 HSV → RGB with hue in sectors [0, 6); matches Python's ``colorsys.hsv_to_rgb``."""
    sector = wp.floor(hue6)
    f = hue6 - sector
    i = int(sector) % 6
    p = value * (1.0 - saturation)
    q = value * (1.0 - saturation * f)
    t = value * (1.0 - saturation * (1.0 - f))
    if i == 0:
        return wp.vec3(value, t, p)
    if i == 1:
        return wp.vec3(q, value, p)
    if i == 2:
        return wp.vec3(p, value, t)
    if i == 3:
        return wp.vec3(p, q, value)
    if i == 4:
        return wp.vec3(t, p, value)
    return wp.vec3(value, p, q)


@wp.func
def paper_color(x: float, y: float, scale: float, exponent: float):
    """Wang 2023 Algorithm 1: texture-space point (x, y) → RGB in [0, 1]³."""
    hue6 = (wp.atan2(y, x) + PI) / (2.0 * PI) * 6.0
    saturation = wp.min(wp.pow(wp.sqrt(x * x + y * y) / scale, exponent), 1.0)
    return hsv_to_rgb(hue6, saturation, 1.0)


@wp.kernel
def velocity_color_kernel(
    velocity: wp.array(dtype=wp.vec3), scale: float, exponent: float, rgb: wp.array(dtype=wp.vec3)
):
    """Colour from velocity space (v_x, v_y) in m/s."""
    i = wp.tid()
    v = velocity[i]
    rgb[i] = paper_color(v[0], v[1], scale, exponent)


@wp.kernel
def position_color_kernel(
    position: wp.array(dtype=wp.vec3), centre: wp.vec3, scale: float, exponent: float, rgb: wp.array(dtype=wp.vec3)
):
    """Colour from position space: (p − centre) projected on x–y, in m."""
    i = wp.tid()
    p = position[i] - centre
    rgb[i] = paper_color(p[0], p[1], scale, exponent)


def color_scale(scene: Scene) -> float:
    """The magnitude that maps to full saturation: ``color.scale``, or for ``auto`` an estimate
    fixed from the scene alone, before the run, so that every frame written while the run goes and
    any later render use the same scale (no flicker, no second pass over the frames). Velocity
    space: the speed a particle reaches falling freely from the top of the fluid's start (blocks,
    nozzles) to the bottom of the container, sqrt(v0² + 2|g|H), v0 the fastest start; position
    space: the container's (else the starting fluid's) half-diagonal in the x–y plane."""
    color = scene.color or Color()
    if color.scale != "auto":
        return color.scale
    fluid = [np.asarray(b, dtype=float) for b in scene.fluid_extent()]
    box = container_bounds(scene) if scene.container is not None else fluid
    if color.space == "position":
        return float(np.linalg.norm((box[1] - box[0])[:2]) / 2) or 1.0
    g = np.asarray(scene.physics.gravity, dtype=float)
    up = -g / max(float(np.linalg.norm(g)), 1e-30)
    drop = max(0.0, float((_corners(*fluid) @ up).max() - (_corners(*box) @ up).min()))
    v0 = max([float(np.linalg.norm(b.velocity)) for b in scene.fluid_blocks] + [e.speed for e in scene.emitters])
    return float(np.sqrt(v0**2 + 2.0 * float(np.linalg.norm(g)) * drop)) or 1.0


def container_bounds(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """World bounds (m) of the scene's container, kept by its settings: the colours of every frame
    ask for them, and a mesh container would otherwise be read from its file each time."""
    return _bounds(scene.container.model_dump_json())


@functools.lru_cache(maxsize=8)
def _bounds(container_json: str) -> tuple[np.ndarray, np.ndarray]:
    return ContainerGeometry(TypeAdapter(Container).validate_json(container_json)).bounds()


def _corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The eight corners (8, 3) of the box [lo, hi]."""
    return np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(3, -1).T


def color_centre(scene: Scene, positions: np.ndarray) -> np.ndarray:
    """Origin of the paper's position colouring: the container's centre, else the fluid's."""
    if scene.container is not None:
        lo, hi = container_bounds(scene)
        return (lo + hi) / 2
    return positions.mean(axis=0) if len(positions) else np.zeros(3)
