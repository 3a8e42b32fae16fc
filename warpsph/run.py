"""One simulation run: scene → particles → solver → frames and ``manifest.json``."""

from __future__ import annotations

import contextlib
import platform
import sys
import time
from pathlib import Path

import numpy as np
import warp as wp
import yaml
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

import warpsph
from warpsph import checkpoint
from warpsph.atomic import atomic_write_bytes, atomic_write_json
from warpsph.color import color_centre, color_scale, position_color_kernel, velocity_color_kernel
from warpsph.config import Scene, frame_count
from warpsph.core.boundaries import periods
from warpsph.core.driver import Simulation
from warpsph.device import resolve_device
from warpsph.errors import ConfigError, OutputError, SimulationDiverged
from warpsph.forces.pressure import hydrostatic_density
from warpsph.geometry import sample_fluid_block
from warpsph.io.sinks import wants_sinks
from warpsph.io.writer import open_writer
from warpsph.monitor import HealthMonitor
from warpsph.preflight import check_disk, check_memory, host_free_bytes
from warpsph.shapes import ContainerGeometry
from warpsph.timestep import time_step_warnings


def initial_particles(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Positions, velocities (n, 3), densities and pressures (n,) of every fluid block, in scene
    order: ρ0 and 0, or for blocks marked ``hydrostatic`` the pressure ρ0 |g| d at the depth d below
    the block's top and the density the EOS turns into it (WCSPH; DFSPH sums its density)."""
    rng = np.random.default_rng(scene.seed)
    spacing, phys = scene.particles.spacing, scene.physics
    g = np.asarray(phys.gravity, dtype=float)
    down = g / max(float(np.linalg.norm(g)), 1e-30)
    positions, velocities, densities, pressures = [np.zeros((0, 3))], [np.zeros((0, 3))], [np.zeros(0)], [np.zeros(0)]
    for block in scene.fluid_blocks:
        x = sample_fluid_block(block, spacing, rng)
        positions.append(x)
        velocities.append(np.tile(block.velocity, (len(x), 1)))
        rho, p = np.full(len(x), phys.rest_density), np.zeros(len(x))
        if block.hydrostatic:
            corners = np.array(np.meshgrid(*zip(block.min, block.max), indexing="ij")).reshape(3, -1).T
            depth = x @ down - (corners @ down).min()
            p = phys.rest_density * float(np.linalg.norm(g)) * np.maximum(depth, 0.0)
            if phys.solver == "wcsph":
                rho = hydrostatic_density(depth, phys.rest_density, float(np.linalg.norm(g)), phys.eos)
        densities.append(rho)
        pressures.append(p)
    return tuple(np.concatenate(a) for a in (positions, velocities, densities, pressures))


def build_solver(scene: Scene, device: str | None = None) -> Simulation:
    """Sample the fluid and the container and set up the solver on ``device`` (default the scene's).

    Raises :class:`ConfigError` for a scene without fluid particles or with fluid outside its container.
    """
    positions, velocities, densities, pressures = initial_particles(scene)
    if len(positions) == 0 and not scene.emitters:
        raise ConfigError("fluid_blocks: no block holds a particle at this spacing; enlarge a block or add an emitter")
    container = None
    if scene.container is not None:
        container = ContainerGeometry(scene.container, tuple(periods(scene)))
        phi = container.distance(positions) if len(positions) else np.zeros(0)
        outside = np.flatnonzero(phi > 0.0)
        if len(outside):
            raise ConfigError(
                f"fluid_blocks: {len(outside)} particles lie outside the container (e.g. at "
                f"{np.round(positions[outside[0]], 4).tolist()} m); move the blocks inside it"
            )
        inside = phi < -0.25 * scene.particles.spacing  # none in the wall's first half layer
        positions, velocities, densities, pressures = (a[inside] for a in (positions, velocities, densities, pressures))
    return Simulation(scene, positions, velocities, container, device, densities, pressures)


def host_copy(solver: Simulation, name: str) -> np.ndarray:
    """A field as a host array that later substeps leave alone (from a GPU, the transfer is the copy)."""
    field = solver.field(name)
    return field if solver.device.is_cuda else field.copy()


def frame_fields(solver: Simulation, scene: Scene, out: int = 0) -> dict[str, np.ndarray]:
    """Copies of position, id and the fields the scene asks for, of the particles inside the
    domain (not the ``out`` ones the monitor counted); nothing else is computed."""
    fields = {"position": host_copy(solver, "position"), "id": host_copy(solver, "id")}
    for name in scene.output.fields:
        if name == "color":
            fields["color"] = particle_colors(solver, scene)
        elif name == "speed":
            fields["speed"] = np.linalg.norm(solver.field("velocity"), axis=1)
        else:
            fields[name] = host_copy(solver, name)
    if out:
        lo, hi = solver.domain_box
        inside = np.all((fields["position"] >= lo) & (fields["position"] <= hi), axis=1)
        fields = {name: value[inside] for name, value in fields.items()}
    return fields


def particle_colors(solver: Simulation, scene: Scene) -> np.ndarray:
    """RGB in [0, 1] of every particle by the paper's Algorithm 1 (Wang 2023)."""
    color = scene.color
    rgb = wp.empty(solver.count, dtype=wp.vec3, device=solver.device)
    if color.space == "velocity":
        wp.launch(velocity_color_kernel, solver.count, inputs=(solver.state.v, color_scale(scene), color.exponent, rgb))
    else:
        centre = color_centre(scene, solver.field("position"))
        inputs = (solver.state.x, wp.vec3(*centre), color_scale(scene), color.exponent, rgb)
        wp.launch(position_color_kernel, solver.count, inputs=inputs)
    return rgb.numpy()


def solve_summary(solver: Simulation) -> str:
    """The progress bar's iterations per step (mean/most) of each iterative pressure solve."""
    return " ".join(
        f"{name} it {r['iterations_mean']:.1f}/{r['iterations_max']}" for name, r in solver.scheme.report().items()
    )


def prepare_output(out_dir: Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"{out_dir}: cannot write the output directory ({exc.strerror}); pass --out DIR") from None


def versions() -> dict[str, str]:
    return {
        "warpsph": warpsph.__version__,
        "warp": wp.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def run_scene(
    scene: Scene,
    out_dir: Path,
    device: str | None = None,
    progress: bool = True,
    low_disk_ok: bool = False,
    resume: bool = False,
) -> dict:
    """Simulate ``scene`` and write its frames and manifest under ``out_dir``; returns the manifest.

    What the run needs is checked first (memory of the device, disk space of ``out_dir``; with
    ``low_disk_ok`` too little disk is a warning), before a process is started or a file written.
    With ``resume``, the run continues from the newest checkpoint in ``out_dir`` (frames after it
    are written again, and appended up to the scene's end time). Raises :class:`SimulationDiverged`
    after writing a ``diverged`` manifest.
    """
    start = time.perf_counter()
    device = resolve_device(device or scene.device)
    target = wp.get_device(device)
    estimate = check_memory(scene, float(target.free_memory), target.name, None if target.is_cpu else host_free_bytes())
    disk_warning = check_disk(scene, out_dir, estimate.particles, warn_only=low_disk_ok)
    saved = checkpoint.latest(out_dir, scene) if resume else None
    phases: dict = {"setup": 0.0, "simulate": 0.0, "output": 0.0}
    if scene.output.render is not None:  # no OpenGL: one line before anything is written
        from warpsph.render import check_backend

        check_backend()
    writer = open_writer(scene)  # a writer process imports its libraries while the solver is built
    try:
        solver = build_solver(scene, device)  # bad geometry is reported before anything is written
        prepare_output(out_dir)
        atomic_write_bytes(out_dir / "scene.resolved.yaml", yaml.safe_dump(scene.model_dump(mode="json")).encode())
        # the writer wrote the checkpoint after every frame before it was on disk
        writer.open(out_dir, list(enumerate(saved["meta"]["run"]["times"])) if saved else ())
    except BaseException:
        writer.abandon()
        raise
    warnings = time_step_warnings(solver) + ([disk_warning] if disk_warning else [])
    for line in warnings:
        print(f"warning: {line}", file=sys.stderr)
    monitor = HealthMonitor(solver)
    manifest = {
        "scene": scene.name,
        "scene_sha256": scene.digest(),
        "status": "running",
        "particles": solver.count,
        "boundary_particles": 0 if solver.walls is None else len(solver.walls),
        "scheme": solver.scheme.name,
        "device": str(solver.device.name),
        "device_alias": solver.device.alias,
        "versions": versions(),
        "fps": scene.time.fps,
        "frames": 0,
        "warnings": warnings,
    }
    phases["setup"] = time.perf_counter() - start
    frames = frame_count(scene)
    errors: list[float] = []
    times: list[float] = []
    first = 1
    if saved:
        run = checkpoint.restore(solver, monitor, saved)
        errors, times, first = run["errors"], run["times"], run["frame"] + 1
        phases["simulate"] = run["simulate_s"]
        manifest["frames"] = first
        manifest["resumed_from_frame"] = run["frame"]
    every = scene.output.checkpoint.every_frames if scene.output.checkpoint else 0

    def output(index: int) -> None:
        t0 = time.perf_counter()
        # frame 0 is checked here; later frames were checked by the last chunk of advance_to
        errors.append(monitor() if index == 0 else monitor.deviation)
        times.append(solver.time)
        if wants_sinks(scene):
            writer.submit(index, solver.time, frame_fields(solver, scene, monitor.out))
        manifest["frames"] = index + 1
        if every and (index % every == 0 or index == frames):
            run = {"frame": index, "errors": errors, "times": times, "simulate_s": phases["simulate"]}
            data = checkpoint.encode(solver, monitor, run)
            writer.checkpoint(checkpoint.path_of(out_dir, index), data, scene.output.checkpoint.keep)
            solver.neighbors.invalidate()  # a resumed run rebuilds its lists here; so does this one
        phases["output"] += time.perf_counter() - t0

    def finish(status: str, **extra) -> dict:
        phases["writer_threads"] = writer.seconds  # per sink, overlapped with the simulation
        manifest["warnings"] = warnings + monitor.warnings
        manifest.update(
            status=status,
            particles=solver.count,
            particles_emitted=solver.emitted,
            particles_out=monitor.out,
            steps=solver.steps,
            simulated_time_s=solver.time,
            wall_time_s=time.perf_counter() - start,
            phase_wall_time_s=phases,
            density_error={"max": max(errors, default=0.0), "mean": float(np.mean(errors)) if errors else 0.0},
            pressure_solves=solver.scheme.report(),
            **extra,
        )
        atomic_write_json(out_dir / "manifest.json", manifest)
        return manifest

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("t = {task.completed:.4f} / {task.total:.4f} s"),
        TextColumn("|ρ/ρ0−1| = {task.fields[error]:.2e}"),
        TextColumn("{task.fields[solves]}"),
        TimeRemainingColumn(),
    )
    try:
        if not saved:
            output(0)
        with Progress(*columns, disable=not progress, transient=False) as bar:
            task = bar.add_task(scene.name, total=scene.time.end_time, error=errors[-1], solves="")
            for index in range(first, frames + 1):
                t0 = time.perf_counter()
                solver.advance_to(min(index / scene.time.fps, scene.time.end_time), check=monitor)
                phases["simulate"] += time.perf_counter() - t0
                output(index)
                bar.update(task, completed=solver.time, error=errors[-1], solves=solve_summary(solver))
        t0 = time.perf_counter()
        writer.close()
        phases["writer_drain"] = time.perf_counter() - t0  # waiting for the last frames to be written
    except SimulationDiverged as exc:
        writer.close()  # every frame before the divergence is finite and gets written
        finish("diverged", criterion=exc.criterion, diagnostic=str(exc))
        raise
    except (KeyboardInterrupt, OutputError) as exc:
        with contextlib.suppress(OutputError, OSError):  # the first error is the one to report
            writer.close()
            finish("failed", diagnostic=str(exc) or "interrupted")
        raise
    return finish("completed")
