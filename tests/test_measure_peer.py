"""benchmarks/measure_peer.py on synthetic SPlisHSPlasH-like run directories whose answers are known.

Each directory is laid out as SPlisHSPlasH leaves it: ``vtk/ParticleData_Fluid_K.vtk`` (legacy VTK 4.x,
binary, points with vertex cells and FIELD arrays named as its exporter names them) and a
``stdout.txt`` with ``EXPORTFRAME K t`` lines and the end-of-run counters.
"""

import json
import math
from pathlib import Path

import meshio
import numpy as np
import pytest

from benchmarks import measure_peer
from warpsph.reference import MARTIN_MOYCE_FRONT, MARTIN_MOYCE_HEIGHT

RHO0, G = 1000.0, 9.81
STATISTICS = """
Time sum: SimStep: 1234.5 ms
Average number: Time step size: 0.001
Average number: DFSPH - iterations: 8.5
Average number: DFSPH - iterationsV: 2.25
Total number: Time step size: 1.25
Total number: DFSPH - iterations: 10625
Total number: DFSPH - iterationsV: 2812.5
"""


def write_run(run: Path, frames: list[tuple[float, np.ndarray, dict[str, np.ndarray]]]) -> Path:
    """A run directory with one VTK file and one EXPORTFRAME line per (time, positions, arrays)."""
    (run / "vtk").mkdir(parents=True)
    lines = ["SPlisHSPlasH version: 2.16.0", "Initialize fluid particles"]
    for k, (time, position, arrays) in enumerate(frames, start=1):
        n = len(position)
        data = {"id": np.arange(n, dtype=np.uint32), **{name: a.astype(np.float32) for name, a in arrays.items()}}
        mesh = meshio.Mesh(position.astype(np.float32), [("vertex", np.arange(n)[:, None])], point_data=data)
        meshio.vtk.write(run / "vtk" / f"ParticleData_Fluid_{k}.vtk", mesh, fmt_version="4.2", binary=True)
        lines.append(f"EXPORTFRAME {k} {time:.9g}")
    (run / "stdout.txt").write_text("\n".join(lines) + STATISTICS)
    return run


# --- hydrostatic -------------------------------------------------------------------------------

DX, DT = 0.01, 0.001
TOP = 0.12  # the column of configs/hydrostatic.yaml: [0, 0.1] × [0, 0.12] × [0, 0.05] m


def column() -> np.ndarray:
    """The tank's fluid on a lattice of spacing DX, plus one particle that escaped below the floor."""
    axes = [DX * (np.arange(round(n / DX)) + 0.5) for n in (0.1, TOP, 0.05)]
    lattice = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return np.vstack([lattice, [[0.05, -0.05, 0.025]]])


def tank_frame(time: float, factor: float, seed: int) -> tuple[float, np.ndarray, dict[str, np.ndarray]]:
    """Pressure ``factor`` × ρ0 g d, stored as DFSPH exports it: X = p ρ0/ρ² · Δt², ρ not ρ0."""
    x = column()
    density = np.random.default_rng(seed).uniform(980.0, 1040.0, len(x))
    pressure = factor * RHO0 * G * (TOP - x[:, 1])
    pressure[-1] = 1e6  # the escaped particle's: must be left out
    arrays = {
        "velocity": np.zeros_like(x),
        "density": density,
        "p_/_rho^2": pressure * RHO0 / density**2 * DT**2,
        "p_v_/_rho^2": np.zeros(len(x)),
    }
    return time, x, arrays


def depth_share() -> float:
    """RMS of d/H over the metric's probes (Δx/2 apart, one support radius 2Δx inside the fluid):
    a pressure off by a fraction f everywhere reads L2 = f × this."""
    h = 2 * DX
    y = np.arange(h, TOP - h + 1e-9, 0.5 * DX)
    return float(np.sqrt(np.mean(((TOP - y) / TOP) ** 2)))


@pytest.fixture
def tank(tmp_path: Path) -> Path:
    """Exact hydrostatic pressure to t = 1 s, then a frame with it doubled (for ``--until``)."""
    frames = [tank_frame(t, 1.0, k) for k, t in enumerate((0.5, 0.75, 1.0))] + [tank_frame(1.25, 2.0, 3)]
    return write_run(tmp_path / "tank", frames)


def test_hydrostatic_exact_pressure_reads_zero(tank: Path):
    result = measure_peer.measure("hydrostatic", tank, DX, dt=DT, until=1.0)
    assert result["pressure_l2"] < 1e-5 and result["pressure_linf"] < 1e-5 and result["pressure_scatter"] < 1e-5
    assert (result["frames"], result["frames_averaged"], result["t_end"]) == (3, 2, 1.0)
    assert (result["particles"], result["escaped"]) == (600, 1)


def test_hydrostatic_until_and_a_wrong_pressure(tank: Path, tmp_path: Path):
    doubled = measure_peer.measure("hydrostatic", tank, DX, dt=DT)  # the last 0.25 s: frames at 1.0 and 1.25
    assert doubled["frames_averaged"] == 2 and doubled["pressure_l2"] == pytest.approx(0.5 * depth_share(), rel=1e-4)
    off = write_run(tmp_path / "off", [tank_frame(t, 1.1, k) for k, t in enumerate((0.75, 1.0))])
    result = measure_peer.measure("hydrostatic", off, DX, dt=DT)
    assert result["pressure_l2"] == pytest.approx(0.1 * depth_share(), rel=1e-4)


def test_cli_prints_one_json_line_with_the_solver_statistics(tank: Path, capsys: pytest.CaptureFixture):
    measure_peer.main(["hydrostatic", str(tank), "--spacing", str(DX), "--dt", str(DT), "--until", "1"])
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1
    result = json.loads(lines[0])
    assert result["pressure_l2"] < 1e-5
    assert result["steps"] == 1250 and result["mean_pressure_iterations"] == 8.5
    assert result["mean_divergence_iterations"] == 2.25 and result["mean_dt"] == 0.001
    assert result["simstep_sum_s"] == pytest.approx(1.2345)
    with pytest.raises(SystemExit):
        measure_peer.main(["hydrostatic", str(tank), "--spacing", str(DX)])  # no --dt: no pressure


# --- dam break ---------------------------------------------------------------------------------

A = 0.1  # the column of configs/dam_break_slab.yaml: a × 2a from x = 0


def dam_frames(time_scale: float) -> list[tuple[float, np.ndarray, dict[str, np.ndarray]]]:
    """A front that follows Martin & Moyce's table and a back-wall column that follows their heights,
    at every tabulated time (front T = t√(2g/a), height τ = t√(g/a)); their times × ``time_scale``.
    Each frame: the leading particle, the back wall's top particle, one particle far outside the box."""
    t_front = MARTIN_MOYCE_FRONT[:, 0] / math.sqrt(2 * G / A)
    t_height = MARTIN_MOYCE_HEIGHT[:, 0] / math.sqrt(G / A)
    times = np.union1d(t_front, t_height[t_height <= t_front[-1]])
    frames = []
    for t in times:
        z = np.interp(t, t_front, MARTIN_MOYCE_FRONT[:, 1])
        height = np.interp(t, t_height, MARTIN_MOYCE_HEIGHT[:, 1])
        front = (z * A - 0.5 * DX, 0.5 * DX, 0.025)  # its extent reaches x = Z a
        wall = (0.5 * DX, 2 * A * height - 0.5 * DX, 0.025)  # its extent reaches y = H · 2a
        x = np.array([front, wall, (0.7, 0.1, 0.025)])
        frames.append((t * time_scale, x, {"velocity": np.zeros_like(x), "density": np.full(3, RHO0)}))
    return frames


def test_dam_break_following_martin_moyce_reads_zero(tmp_path: Path):
    result = measure_peer.measure("dam_break", write_run(tmp_path / "dam", dam_frames(1.0)), DX)
    assert result["front_time_rms"] < 1e-5 and result["height_rms"] < 1e-5
    assert abs(result["release_offset_T"]) < 1e-5 and result["escaped"] == 1


def test_dam_break_front_ten_percent_early(tmp_path: Path):
    result = measure_peer.measure("dam_break", write_run(tmp_path / "dam", dam_frames(0.9)), DX)
    assert result["front_time_rms"] == pytest.approx(0.1, rel=1e-4)
    assert result["release_offset_T"] > 0 and result["front_time_rms_after_offset"] < result["front_time_rms"]
