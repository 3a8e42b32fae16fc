"""What a run will need, estimated from the scene before anything is allocated, started or written:
particles (fluid, walls, emitter reserves) against the device's free memory, and the frames it will
write against the output folder's free disk space. Each refusal is one line naming the key, the
value and the fix (:class:`ConfigError`, exit 2)."""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from warpsph.config import Scene, frame_count
from warpsph.errors import ConfigError
from warpsph.shapes import ContainerGeometry

# Device bytes per particle, rounded up from what `Simulation.nbytes_per_particle` reports (README,
# Benchmarks: 360–550 B a fluid particle without the walls' share, the lists sized for a settled
# fluid and grown by builds that overflowed them; 60 B a wall particle; DFSPH adds five scalars and
# their saved copies, 40 B), and the host's share while sampling.
FLUID_BYTES = 640
WALL_BYTES = 64
HOST_BYTES = 160  # float64 positions, velocities, densities and pressures, and the container test
FIELD_BYTES = {"velocity": 12, "density": 4, "pressure": 4, "speed": 4, "color": 12}
FRAME_OVERHEAD = 16  # position (float32 × 3) and id per particle
# A surface mesh per particle, bounded from above: a cube of 1e4 particles gives 1.5 vertices and 3
# triangles per particle (fewer as it grows), 36 B per vertex (point, normal, colour) + 12 per triangle
SURFACE_BYTES = 100


@dataclass(frozen=True)
class Estimate:
    fluid: int  # particles in the blocks
    reserve: int  # particles the emitters can release
    walls: int  # wall particles of the container and gates

    @property
    def particles(self) -> int:
        return self.fluid + self.reserve

    def device_bytes(self) -> float:
        return self.particles * FLUID_BYTES + self.walls * WALL_BYTES


def estimate(scene: Scene) -> Estimate:
    """Particle counts from the geometry alone (lattice volumes; the container's shell one support
    radius thick over its bounding box's surface), without sampling anything."""
    dx, h = scene.particles.spacing, scene.particles.support_radius
    fluid = sum(math.prod(math.floor((hi - lo) / dx) + 1 for lo, hi in zip(b.min, b.max)) for b in scene.fluid_blocks)
    reserve = sum(e.flow_rate * max(e.end_time - e.start_time, 0.0) / dx**3 for e in scene.emitters)
    walls = 0.0
    if scene.container is not None:
        lo, hi = ContainerGeometry(scene.container).bounds()
        a, b, c = np.subtract(hi, lo) + 2 * h
        walls = 2 * (a * b + b * c + c * a) * h / dx**3
    walls += sum(math.prod((hi - lo) / dx + 1 for lo, hi in zip(g.min, g.max)) for g in scene.gates)
    return Estimate(int(fluid), int(reserve), int(walls))


def check_memory(scene: Scene, free_bytes: float, device_name: str, host_free_bytes: float | None) -> Estimate:
    """Refuse a scene whose particles would not fit the device's free memory, or the host's while
    the host samples them (``host_free_bytes`` None: the device is the host, one memory for both)."""
    est = estimate(scene)
    host = (est.particles + est.walls) * HOST_BYTES
    needs = [(est.device_bytes() + (host if host_free_bytes is None else 0.0), free_bytes, device_name)]
    if host_free_bytes is not None:
        needs.append((host, host_free_bytes, "the host"))
    for need, free, where in needs:
        if need > free:
            refuse(scene, est, need, free, where)
    return est


def refuse(scene: Scene, est: Estimate, need: float, free: float, where: str) -> None:
    """The one line for particles that do not fit: the emitter's key when its reserve is most of
    them, else the spacing, with the value that would fit."""
    what = (
        f"about {est.particles:.3g} particles (fluid {est.fluid:.3g}, emitter reserve {est.reserve:.3g}) and "
        f"{est.walls:.3g} wall particles, {need:.3g} bytes on {where}, which has {free:.3g} free"
    )
    if est.reserve > est.fluid + est.walls:
        k, e = max(enumerate(scene.emitters), key=lambda ke: ke[1].flow_rate * (ke[1].end_time - ke[1].start_time))
        raise ConfigError(
            f"emitters.{k}: flow_rate {e.flow_rate:g} m³/s from {e.start_time:g} to {e.end_time:g} s needs {what}; "
            "lower its flow_rate or shorten its time window"
        )
    fit = (free / need) ** (1.0 / 3.0)
    raise ConfigError(
        f"particles.spacing: {scene.particles.spacing:g} m gives {what}; raise particles.spacing to at least "
        f"{scene.particles.spacing / fit:.3g} m or shrink fluid_blocks"
    )


def host_free_bytes() -> float:
    """Memory the host can still give (bytes): its available physical pages."""
    return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))


def frame_bytes(scene: Scene, particles: int) -> float:
    """Disk bytes of one output frame, uncompressed, in every stored format (plus its PNG)."""
    out = scene.output
    per_particle = FRAME_OVERHEAD + sum(FIELD_BYTES[f] for f in out.fields)
    png = out.render.size[0] * out.render.size[1] if out.render is not None else 0
    surfaces = len({"usd", "vtu"} & set(out.formats)) if out.surface is not None else 0
    return (len(out.formats) * per_particle + surfaces * SURFACE_BYTES) * particles + png


def check_disk(scene: Scene, out_dir: Path, particles: int, warn_only: bool = False) -> str | None:
    """Refuse (or, ``warn_only``, return a warning for) outputs larger than the free disk space."""
    frames = frame_count(scene) + 1
    need = frames * frame_bytes(scene, particles)
    where = next(p for p in (out_dir.resolve(), *out_dir.resolve().parents) if p.exists())
    free = shutil.disk_usage(where).free
    if need <= free:
        return None
    line = (
        f"time.fps: {scene.time.fps:g} frames/s for {scene.time.end_time:g} s is {frames:.3g} frames of about "
        f"{need / frames:.3g} bytes, {need:.3g} bytes in all, and {where} has {free:.3g} free; lower time.fps "
        "or time.end_time, or store fewer output.formats and output.fields"
    )
    if warn_only:
        return line
    raise ConfigError(line)
