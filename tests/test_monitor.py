"""The monitor catches a non-finite particle, a too-long fixed step and energy from nowhere, and
names the particle; the adaptive step honours the surface-tension limit."""

import json

import numpy as np
import pytest

from warpsph.cli import main
from warpsph.errors import SimulationDiverged
from warpsph.io.export import read_run_frames
from warpsph.monitor import HealthMonitor
from warpsph.reader import scene_from_dict
from warpsph.run import build_solver


def test_injected_nan_is_caught_with_the_particle_id():
    scene = scene_from_dict(
        {
            "name": "nan",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.05, 0.05, 0.05]}],
            "time": {"end_time": 1.0},
        }
    )
    solver = build_solver(scene)
    check = HealthMonitor(solver)
    for _ in range(40):  # past a re-sort by cell, so rows and ids differ
        solver.substep(1.0)
    check()  # healthy: no error
    v = solver.field("velocity")
    row = 17
    v[row] = [np.nan, 0.0, 0.0]
    solver.state.v.assign(np.concatenate([v, solver.state.v.numpy()[solver.count :]]))
    with pytest.raises(
        SimulationDiverged, match=f"particle {solver.field('id')[row]}: position or velocity is not finite"
    ):
        check()


def test_energy_from_nowhere_is_caught_with_the_fastest_particle():
    scene = scene_from_dict(
        {
            "name": "energy",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.05, 0.05, 0.05]}],
            "physics": {"gravity": [0.0, 0.0, 0.0], "eos": {"type": "tait", "speed_of_sound": 10.0}},
            "time": {"end_time": 1.0},
        }
    )
    solver = build_solver(scene)
    check = HealthMonitor(solver)
    check()  # the budget: at rest, so ½ (0.1 c)² = 0.5 J/kg
    for _ in range(5):
        solver.substep(1.0)
    check()
    v = solver.field("velocity")
    row = 5
    v[:] = [0.5, 0.0, 0.0]  # 0.125 J/kg: within the budget
    solver.state.v.assign(v)
    check()
    v[row] = [12.0, 0.0, 0.0]  # one particle: + 72 J/kg / 125 particles ≈ 0.58 J/kg > 0.5 × 0.5
    solver.state.v.assign(v)
    with pytest.raises(SimulationDiverged, match=f"particle {solver.field('id')[row]} .*mechanical energy grew"):
        check()


def test_a_fixed_step_ten_times_the_cfl_limit_stops_at_once_with_the_step_that_would_do(tmp_path, capsys):
    code = main(stress_args(tmp_path, "time.dt=1.1e-3"))
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert code == 3 and manifest["criterion"] == "cfl" and manifest["steps"] <= 64
    assert "Courant number" in manifest["diagnostic"] and "remedy: set time.dt ≤ 0.000114" in manifest["diagnostic"]


def test_the_adaptive_step_keeps_to_the_surface_tension_limit():
    from warpsph.kernels import cohesion_volume_integral

    spacing, gamma = 0.01, 200.0
    scene = scene_from_dict(
        {
            "name": "tension",
            "device": "cpu",
            "particles": {"spacing": spacing},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.05, 0.05, 0.05]}],
            "physics": {"gravity": [0.0, 0.0, 0.0], "surface_tension": {"coefficient": gamma}},
            "time": {"end_time": 1.0},
        }
    )
    solver = build_solver(scene)
    solver.substep(1.0)
    # ∫|C| dV against a lattice sum Σ_j |C(r_j)| Δx³ at Δx = h/8 (C from Akinci 2013 eq. 2)
    h, dx = 1.0, 1.0 / 8
    g = np.arange(-8, 9) * dx
    r = np.linalg.norm(np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3), axis=1)
    r = r[r < h]
    c = np.where(2 * r <= h, 2 * (h - r) ** 3 * r**3 - h**6 / 64, (h - r) ** 3 * r**3) * 32 / (np.pi * h**9)
    assert cohesion_volume_integral() == pytest.approx(np.abs(c).sum() * dx**3, rel=0.03)
    limit = 0.25 * np.sqrt(spacing / (gamma * (2.0 + 1000.0 * cohesion_volume_integral())))
    cfl = 0.4 * spacing / 20.0
    assert limit < cfl  # the surface-tension limit is the one that binds here
    assert float(solver.clock.numpy()[1]) == pytest.approx(limit, rel=1e-5)


def test_a_too_soft_fluid_thrown_at_a_wall_stops_on_density_and_writes_no_nan(tmp_path):
    scene = tmp_path / "soft.yaml"
    scene.write_text(
        """
name: soft
device: cpu
particles: {spacing: 0.01}
fluid_blocks: [{min: [0.02, 0.0, 0.0], max: [0.08, 0.06, 0.05], velocity: [-20.0, 0.0, 0.0]}]
container: {type: box, min: [0, 0, 0], max: [0.2, 0.1, 0.05]}
physics: {eos: {type: tait, speed_of_sound: 2.0}}
time: {end_time: 0.05, fps: 400, dt: 1.0e-4}
output: {formats: [vtu], fields: [velocity, density]}
"""
    )
    code = main(["run", str(scene), "--out", str(tmp_path / "run"), "--quiet"])
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert code == 3 and manifest["status"] == "diverged" and manifest["criterion"] == "density"
    assert "remedy" in manifest["diagnostic"]
    frames = read_run_frames(tmp_path / "run")
    assert frames and all(np.isfinite(f["position"]).all() and np.isfinite(f["density"]).all() for f in frames)


def stress_args(tmp_path, *sets):
    base = str(__import__("pathlib").Path(__file__).parents[1] / "configs" / "stress" / "base.yaml")
    return [
        "run",
        base,
        "--out",
        str(tmp_path / "run"),
        "--quiet",
        "--device",
        "cpu",
        *[x for s in sets for x in ("--set", s)],
    ]


@pytest.mark.parametrize(
    ("sets", "expected"),
    [
        (["fluid_blocks.0.min=[0.5, 0.0, 0.0]", "fluid_blocks.0.max=[0.55, 0.05, 0.017]"], "outside the container"),
        (
            ["fluid_blocks=[{min: [0.1, 0.05, 0.0], max: [0.1, 0.05, 0.0]}]"],
            "fluid_blocks.0: from [0.1, 0.05, 0.0] to [0.1, 0.05, 0.0] m holds no particle",
        ),
        (["container.max=[0.4, 0.17145, 0.005]"], "narrower than the support radius"),
    ],
    ids=["outside-container", "empty-block", "container-below-h"],
)
def test_impossible_geometry_is_rejected_before_anything_is_written(tmp_path, capsys, sets, expected):
    assert main(stress_args(tmp_path, *sets)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0]
    assert not (tmp_path / "run").exists()


def test_fixed_time_step_above_the_limit_is_honoured_with_a_warning(tmp_path, capsys):
    code = main(stress_args(tmp_path, "time.dt=2.0e-4", "time.end_time=0.002"))
    err = capsys.readouterr().err
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert "time.dt = 0.0002 s is" in err and "stable limit" in err and manifest["warnings"]
    assert code == 0 and manifest["steps"] in (10, 11)  # 0.002 s / 2e-4 s (+ a float32 remainder step)


def test_coincident_particles_get_finite_forces_from_every_term():
    block = {"min": [0.0, 0.0, 0.0], "max": [0.04, 0.04, 0.04]}
    scene = scene_from_dict(
        {
            "name": "twins",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": [block, block],  # every particle has a twin at distance 0
            "container": {"type": "box", "min": [0, 0, 0], "max": [0.1, 0.1, 0.1]},
            "physics": {"viscosity": 1e-3, "artificial_viscosity": 0.05, "wall_friction": 0.02,
                        "surface_tension": {"coefficient": 0.5}},
            "time": {"end_time": 1.0},
        }
    )  # fmt: skip
    solver = build_solver(scene)
    solver.substep(1.0)
    assert np.isfinite(solver.field("acceleration")).all() and np.isfinite(solver.field("velocity")).all()
    assert solver.field("density").mean() > 1.5 * scene.physics.rest_density  # the twins double it


@pytest.mark.parametrize("max_out", [1.0, 0.05])
def test_particles_thrown_out_of_an_open_box_are_out_or_a_divergence(tmp_path, max_out):
    scene = tmp_path / "throw.yaml"
    scene.write_text(
        f"""
name: throw
device: cpu
particles: {{spacing: 0.01}}
fluid_blocks: [{{min: [0.02, 0.0, 0.02], max: [0.06, 0.04, 0.06], velocity: [0.0, 6.0, 0.0]}}]
container: {{type: box, min: [0, 0, 0], max: [0.08, 0.08, 0.08], open_top: true}}
physics: {{gravity: [0.0, -9.81, 0.0]}}
time: {{end_time: 0.06, fps: 50}}
monitor: {{max_out_fraction: {max_out}}}
output: {{formats: [npz], fields: [velocity]}}
"""
    )
    code = main(["run", str(scene), "--out", str(tmp_path / "run"), "--quiet"])
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    frames = read_run_frames(tmp_path / "run")
    if max_out == 1.0:  # most fly 0.3 m up, past the domain (the box + one box size): out, at rest, unwritten
        out = manifest["particles_out"]
        assert code == 0 and manifest["particles"] == 64 and out > 32
        assert len(frames[0]["position"]) == 64 and len(frames[-1]["position"]) == 64 - out
    else:
        assert code == 3 and manifest["criterion"] == "left_domain" and "out of the domain" in manifest["diagnostic"]
