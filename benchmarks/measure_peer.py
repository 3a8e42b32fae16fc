"""Our accuracy metrics on a run of the peer code SPlisHSPlasH 2.16 (DFSPH), measured from its files.

``python -m pipelines.measure_peer {dam_break,hydrostatic} RUN_DIR --spacing DX [--dt DT] [--until T]``
prints one JSON line:

- ``dam_break``: the scene ``configs/dam_break_slab.yaml`` at ``particles.spacing = DX``, measured
  with ``warpsph.metrics``: the front-timing error against Martin & Moyce (``front_time_rms``,
  ``dam_break_front`` and ``front_time_error``), the release delay and what is left after it
  (``release_offset_T``, ``front_time_rms_after_offset``) and the residual column height's error
  (``height_rms``, ``residual_height`` and ``height_error``).
- ``hydrostatic``: the scene ``configs/hydrostatic.yaml`` at ``particles.spacing = DX``, measured
  with ``warpsph.metrics.hydrostatic_error`` (``pressure_l2``, ``pressure_linf``,
  ``pressure_scatter``, ``density_error``). ``--dt`` (the run's fixed time step) is required: see
  the pressure below. ``--until T`` measures the frames up to t = T only (the hydrostatic metric
  averages the last 0.25 s of what it is given).

Beside them, the solver's statistics from ``stdout.txt`` where it printed them: ``steps``,
``mean_pressure_iterations``, ``mean_divergence_iterations``, ``mean_dt`` (s) and
``simstep_sum_s`` (the sum of its ``SimStep`` timings: the simulate time).

A run directory is what this command leaves (absolute paths; the scenes are in
``docs/peers/splishsplash/``, whose README says how they were run)::

    mkdir -p /abs/DIR
    OMP_NUM_THREADS=1 SPHSimulator --no-gui --no-cache --no-initial-pause \\
        --output-dir /abs/DIR /abs/scene.json > /abs/DIR/stdout.txt

- ``vtk/ParticleData_Fluid_K.vtk``: frame K, legacy VTK 4.1, binary, big-endian: the fluid
  particles (the walls are not exported) as POINTS with vertex cells, and the scene's
  ``particleAttributes`` as FIELD arrays. SPlisHSPlasH's VTK exporter
  (``Simulator/Exporter/ParticleExporter_VTK.cpp``) replaces white space in an attribute's name by
  ``_``, so the attribute ``p / rho^2`` is the array ``p_/_rho^2``. They are read with
  ``meshio.read``, which reads these files as they are (positions in ``points``, the arrays in
  ``point_data``).
- ``stdout.txt``: one ``EXPORTFRAME K t`` line per frame, K its file's number and t its time (s).
  SPlisHSPlasH 2.16 does not print these: the build measured here has one line added at the top of
  ``SimulatorBase::step()``'s export branch (``Simulator/SimulatorBase.cpp``), printing
  ``m_frameCounter`` and the time to 9 digits (docs/peers/splishsplash/README.md). At the end of the
  run it prints its timings and counters (``Time sum: SimStep: X ms``, ``Average number: DFSPH -
  iterations: X``, ...).

Pressure. DFSPH exports ``p / rho^2`` (``SPlisHSPlasH/DFSPH/TimeStepDFSPH.cpp``), the value X its
solver iterates, not p/ρ²:

- ``TimeStepDFSPH::computePressureAccel`` takes a_i = −Σ_j V_j ∇W_ij (X_i + X_j), with V_j the
  volume m_j/ρ0; the momentum equation a_i = −Σ_j m_j (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij then gives
  X = ρ0 p/ρ² (the ρ0 the solver's "multiphase handling" leaves out, as its comment in
  ``pressureSolveIteration`` says of the source term).
- ``TimeStepDFSPH::pressureSolve`` ends (``USE_WARMSTART``) by multiplying X by h² so that the next
  step's warm start is independent of the step size; the frame is exported after the step, so the
  file holds X h².

So p = (X_file / Δt²) · ρ² / ρ0, which needs a fixed step (``cflMethod: 0``, ``timeStepSize``
Δt): the hydrostatic scenes use Δt = 0.1 Δx s. Particles whose centre is more than one spacing
outside the scene's container (escaped through the walls) are left out of both measurements and
counted in ``escaped``.

SPlisHSPlasH is not installed by this project and this script is not part of CI; its test
(``tests/test_measure_peer.py``) runs it on synthetic frames written in the same layout.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import meshio
import numpy as np

from warpsph import metrics
from warpsph.config import Scene
from warpsph.reader import scene_with

ROOT = Path(__file__).resolve().parents[1]
SCENES = {"dam_break": ROOT / "configs" / "dam_break_slab.yaml", "hydrostatic": ROOT / "configs" / "hydrostatic.yaml"}
EXPORT_FRAME = re.compile(r"^EXPORTFRAME (\d+) (\S+)\s*$", re.MULTILINE)
PRESSURE_FIELD = "p / rho^2"


def vtk_name(attribute: str) -> str:
    """The array name SPlisHSPlasH's VTK exporter writes for a particle attribute (white space → ``_``)."""
    return re.sub(r"\s+", "_", attribute)


def frame_times(stdout: str) -> dict[int, float]:
    """Frame number → time (s) from the ``EXPORTFRAME K t`` lines of a run's stdout."""
    times = {int(k): float(t) for k, t in EXPORT_FRAME.findall(stdout)}
    if not times:
        raise ValueError("no 'EXPORTFRAME K t' lines in stdout.txt: the frames' times are unknown")
    return times


def read_frame(path: Path) -> dict[str, np.ndarray]:
    """One exported frame: ``position`` (n, 3) and each point-data array (float64, (n,) or (n, k))."""
    mesh = meshio.read(path)
    frame = {"position": np.asarray(mesh.points, dtype=np.float64)}
    for name, values in mesh.point_data.items():
        values = np.asarray(values, dtype=np.float64)
        frame[name] = values[:, 0] if values.ndim == 2 and values.shape[1] == 1 else values
    return frame


def read_frames(run_dir: Path, until: float | None = None) -> list[dict]:
    """The run's frames in time order, each with its ``time``; with ``until``, those up to t = until
    (a frame less than half an export interval after it counts: frames are written at the first
    step at or past each 1/fps)."""
    times = frame_times((run_dir / "stdout.txt").read_text())
    numbers = sorted(times, key=times.get)
    if until is not None:
        interval = float(np.median(np.diff([times[k] for k in numbers]))) if len(numbers) > 1 else 0.0
        numbers = [k for k in numbers if times[k] <= until + 0.5 * interval]
        if not numbers:
            raise ValueError(f"no frame at or before t = {until:g} s")
    return [{"time": times[k], **read_frame(run_dir / "vtk" / f"ParticleData_Fluid_{k}.vtk")} for k in numbers]


def inside_container(position: np.ndarray, scene: Scene) -> np.ndarray:
    """Mask of the particles whose centre is within one spacing of the scene's container."""
    dx = scene.particles.spacing
    lo, hi = np.asarray(scene.container.min) - dx, np.asarray(scene.container.max) + dx
    return np.all((position >= lo) & (position <= hi), axis=1)


def drop_escaped(frames: list[dict], scene: Scene) -> tuple[list[dict], int]:
    """The frames without particles that left the container, and the most any frame lost."""
    kept, escaped = [], 0
    for frame in frames:
        mask = inside_container(frame["position"], scene)
        escaped = max(escaped, int((~mask).sum()))
        kept.append({k: (v[mask] if isinstance(v, np.ndarray) else v) for k, v in frame.items()})
    return kept, escaped


def peer_pressure(frame: dict, dt: float, rest_density: float) -> np.ndarray:
    """Pressure (Pa) from DFSPH's exported ``p / rho^2`` (X ρ0/ρ² · Δt², see the module's docstring)."""
    stored = frame[vtk_name(PRESSURE_FIELD)]
    return stored / dt**2 * frame["density"] ** 2 / rest_density


def solver_statistics(stdout: str) -> dict[str, float]:
    """Steps, mean iterations, mean step and simulate time from the run's end-of-run report, where present."""

    def number(pattern: str) -> float | None:
        match = re.search(pattern + r":\s*(\S+)", stdout)
        return float(match[1]) if match else None

    total_dt, mean_dt = number(r"Total number: Time step size"), number(r"Average number: Time step size")
    found = {
        "steps": round(total_dt / mean_dt) if total_dt and mean_dt else None,
        "mean_pressure_iterations": number(r"Average number: DFSPH - iterations"),
        "mean_divergence_iterations": number(r"Average number: DFSPH - iterationsV"),
        "mean_dt": mean_dt,
        "simstep_sum_s": None if (ms := number(r"Time sum: SimStep")) is None else ms / 1e3,
    }
    return {k: v for k, v in found.items() if v is not None}


def dam_break_metrics(frames: list[dict], scene: Scene) -> dict[str, float]:
    """Front-timing error, release delay and the error after it, residual-height error."""
    times, fronts = metrics.dam_break_front(frames, scene)
    delay, after = metrics.release_offset(times, fronts)
    return {
        "front_time_rms": metrics.front_time_error(times, fronts),
        "release_offset_T": delay,
        "front_time_rms_after_offset": after,
        "height_rms": metrics.height_error(*metrics.residual_height(frames, scene)),
    }


def hydrostatic_metrics(frames: list[dict], scene: Scene, dt: float) -> dict[str, float]:
    """``warpsph.metrics.hydrostatic_error`` on the frames, pressure converted from ``p / rho^2``."""
    rest_density = scene.physics.rest_density
    with_pressure = [{**f, "pressure": peer_pressure(f, dt, rest_density)} for f in frames]
    return metrics.hydrostatic_error(with_pressure, scene)


def measure(case: str, run_dir: Path, spacing: float, dt: float | None = None, until: float | None = None) -> dict:
    """The JSON record: the run, its frames, our metrics and the solver's statistics."""
    scene = scene_with(SCENES[case], {"particles.spacing": spacing})
    frames, escaped = drop_escaped(read_frames(run_dir, until), scene)
    if case == "dam_break":
        result = dam_break_metrics(frames, scene)
    else:
        if dt is None:
            raise ValueError("hydrostatic: --dt (the run's fixed time step) is needed to convert its pressure")
        result = hydrostatic_metrics(frames, scene, dt)
    return {
        "case": case,
        "run": str(run_dir),
        "spacing": spacing,
        "particles": len(frames[0]["position"]),
        "frames": len(frames),
        "t_end": float(frames[-1]["time"]),
        "escaped": escaped,
        **result,
        **solver_statistics((run_dir / "stdout.txt").read_text()),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", choices=sorted(SCENES))
    parser.add_argument("run_dir", type=Path, help="SPlisHSPlasH output directory with vtk/ and stdout.txt")
    parser.add_argument("--spacing", type=float, required=True, help="particle spacing Δx = 2 × particleRadius (m)")
    parser.add_argument("--dt", type=float, help="the run's fixed time step (s); hydrostatic only, required there")
    parser.add_argument("--until", type=float, help="measure the frames up to this time (s) only")
    args = parser.parse_args(argv)
    if args.case == "hydrostatic" and args.dt is None:
        parser.error("hydrostatic needs --dt (the run's fixed time step) to convert its pressure")
    print(json.dumps(measure(args.case, args.run_dir, args.spacing, args.dt, args.until)))


if __name__ == "__main__":
    main()
