"""Containers of any shape hold their fluid; emitters pour what they promise; the gallery runs."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import warp as wp

from tests import scene_digest
from warpsph.cli import main
from warpsph.config import BoxContainer, CylinderContainer, Emitter
from warpsph.core.boundaries import keep_inside_function
from warpsph.core.emitters import EmitterSchedule
from warpsph.io.export import read_run_frames
from warpsph.reader import load_scene, scene_from_dict
from warpsph.run import build_solver, run_scene
from warpsph.shapes import BOX, REVOLUTION, ContainerGeometry, Shape

ROOT = Path(__file__).parents[1]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))


def slosh_scene(container: dict) -> dict:
    return {
        "name": "slosh",
        "device": "cpu",
        "particles": {"spacing": 0.008},
        "container": container,
        "fluid_blocks": [{"min": [-0.04, 0.01, -0.03], "max": [0.04, 0.05, 0.03], "velocity": [1.5, 0.5, 0.0]}],
        "physics": {"eos": {"type": "tait", "speed_of_sound": 25.0}, "artificial_viscosity": 0.02},
        "time": {"end_time": 0.4, "fps": 25},
        "output": {"formats": ["npz"], "fields": ["velocity"]},
    }


@pytest.mark.parametrize(
    "container",
    [
        {"type": "box", "min": [-0.06, 0.0, -0.04], "max": [0.06, 0.1, 0.04], "rotation_deg": [0, 0, 15]},
        {"type": "cylinder", "radius": 0.06, "height": 0.1, "rotation_deg": [12, 0, 8]},
        {"type": "capsule", "radius": 0.07, "height": 0.06, "rotation_deg": [0, 0, -20], "position": [0, -0.03, 0]},
    ],
    ids=["tilted-box", "tilted-cylinder", "tilted-capsule"],
)
def test_sloshing_fluid_never_leaves_a_closed_tilted_container(tmp_path, container):
    scene = scene_from_dict(slosh_scene(container))
    run_scene(scene, tmp_path, progress=False)
    geometry = ContainerGeometry(scene.container)
    frames = read_run_frames(tmp_path)
    assert len(frames) == 11
    moved = np.abs(frames[-1]["position"].mean(axis=0) - frames[0]["position"].mean(axis=0)).max()
    assert moved > 0.005  # it really sloshed
    for frame in frames:
        assert geometry.distance(frame["position"]).max() <= 0.0  # signed distance to the wall ≥ 0


def test_bottle_walls_follow_its_tilt():
    scene = load_scene(ROOT / "configs" / "candy_ocean.yaml")
    geometry = ContainerGeometry(scene.container)
    walls = geometry.sample_walls(scene.particles.spacing, scene.particles.support_radius)
    local = (walls - geometry.translation) @ geometry.rotation
    radial = np.hypot(local[:, 0], local[:, 2])
    assert local[:, 1].max() <= geometry.top + 1e-9  # no lid over the mouth
    body = (local[:, 1] > 0.01) & (local[:, 1] < 0.07)
    assert radial[body].min() > scene.container.body_radius - 1e-9  # walls outside the body's surface
    assert radial[body].max() < scene.container.body_radius + 2 * scene.particles.spacing + 1e-3


def test_emitted_volume_matches_flow_rate_times_time():
    scene = scene_from_dict(
        {
            "name": "pour",
            "device": "cpu",
            "particles": {"spacing": 0.002},
            "emitters": [
                {"position": [0, 0.3, 0], "flow_rate": 1.0e-4, "speed": 1.0, "start_time": 0.02, "end_time": 0.2}
            ],
            "time": {"end_time": 0.25, "fps": 50},
        }
    )
    solver = build_solver(scene)
    assert solver.count == 0 and solver.capacity > 0
    for t in (0.1, 0.15, 0.2, 0.25):
        solver.advance_to(t)
        expected = 1.0e-4 * (min(t, 0.2) - 0.02)
        assert abs(solver.emitted * 0.002**3 / expected - 1.0) < 0.02, t
    assert solver.count == solver.emitted <= solver.capacity
    assert len(set(solver.field("id").tolist())) == solver.count  # every emitted particle has its own id


@pytest.mark.parametrize("spacing", [0.005, 0.004, 0.0035, 0.003, 0.0025, 0.002, 0.001])
def test_nozzle_layers_are_at_least_a_spacing_apart_and_carry_the_flow_rate(spacing):
    """A layer of n points leaves every n Δx³/Q s, so at speed v it is n Δx² v/Q spacings behind the
    last; under one spacing, the layers overlap and the pressure blows the jet apart."""
    emitter = Emitter(position=(0, 0, 0), direction=(0, -1, 0), flow_rate=1.5e-4, speed=1.2, end_time=1.0)
    schedule = EmitterSchedule.from_emitter(emitter, spacing)
    apart = emitter.speed * schedule.interval / spacing
    assert 1.0 - 1e-9 <= apart < 1.6
    assert len(schedule.layer) * spacing**3 / schedule.interval == pytest.approx(emitter.flow_rate)
    radial = np.linalg.norm(schedule.layer - np.asarray(emitter.position), axis=1)
    assert radial.max() < math.sqrt(emitter.flow_rate / (math.pi * emitter.speed)) + spacing


def test_the_pour_at_a_finer_spacing_stays_in_its_bottle(tmp_path):
    """At 3.5 mm the nozzle's 9 lattice points once brought each layer 0.88 Δx behind the last and
    the jet burst: 37 of 612 particles out of the domain by 0.18 s."""
    overrides = ["device=cpu", "particles.spacing=0.0035", "time.end_time=0.25", "output.render=null",
                 "output.surface=null", "output.formats=[npz]"]  # fmt: skip
    scene = load_scene(ROOT / "configs" / "candy_ocean.yaml", overrides)
    assert run_scene(scene, tmp_path, progress=False)["status"] == "completed"  # raises if it diverged
    geometry = ContainerGeometry(scene.container)
    local = (read_run_frames(tmp_path)[-1]["position"] - geometry.translation) @ geometry.rotation
    assert local[:, 1].min() > 0.0  # none through the bottom
    body = local[:, 1] < scene.container.body_height
    assert np.hypot(local[body, 0], local[body, 2]).max() < scene.container.body_radius  # nor the side


def test_mesh_container_is_loaded_sampled_and_holds_its_fluid(tmp_path):
    scene = load_scene(ROOT / "configs" / "mesh_tank.yaml", ["device=cpu", "time.end_time=0.2", "output.formats=[npz]"])
    geometry = ContainerGeometry(scene.container)
    walls = geometry.sample_walls(scene.particles.spacing, scene.particles.support_radius)
    assert len(walls) > 1000 and geometry.distance(walls).min() > 0
    run_scene(scene, tmp_path, progress=False)
    for frame in read_run_frames(tmp_path):
        assert geometry.distance(frame["position"]).max() <= 0.0


@pytest.mark.parametrize(
    ("text", "expected"),
    [(None, "not found"), ("this is not a mesh\n", "cannot read the mesh")],
    ids=["missing", "bad"],
)
def test_missing_or_unreadable_mesh_is_one_line_exit_2(tmp_path, text, expected):
    if text is not None:
        (tmp_path / "broken.obj").write_text(text)
    scene = (ROOT / "configs" / "mesh_tank.yaml").read_text().replace("meshes/tank.obj", "broken.obj")
    (tmp_path / "scene.yaml").write_text(scene)
    result = subprocess.run(
        [sys.executable, "-m", "warpsph.cli", "run", "scene.yaml", "--end-time", "0.01"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert expected in lines[0] and "broken.obj" in lines[0]


@pytest.mark.parametrize("config", CONFIGS, ids=[c.stem for c in CONFIGS])
def test_every_gallery_scene_validates_and_runs_as_it_was_recorded(config, tmp_path):
    """Its first 0.02 s give the same bits as when ``tests/data/scene_digests.json`` was recorded
    (``python -m tests.scene_digest``), so a refactor that should change no result changes none."""
    assert main(["validate", str(config), "--out", str(tmp_path / "run")]) == 0
    solver = scene_digest.scene_state(config)
    assert solver.steps > 0 and solver.count > 0
    for name in scene_digest.FIELDS:
        assert np.isfinite(solver.field(name)).all()
    assert scene_digest.digest(solver) == scene_digest.recorded()[config.stem]


@wp.kernel
def _keep_inside_each(
    shape: Shape,
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    thickness: float,
    out: wp.array(dtype=wp.spatial_vector),
    keep_inside_kind: int,
):
    i = wp.tid()
    if keep_inside_kind == BOX:
        out[i] = wp.static(keep_inside_function(BOX))(shape, x[i], v[i], thickness)
    else:
        out[i] = wp.static(keep_inside_function(REVOLUTION))(shape, x[i], v[i], thickness)


@pytest.mark.parametrize(
    "container, kind",
    [
        (BoxContainer(min=(0.0, 0.0, 0.0), max=(1.0, 1.0, 1.0)), BOX),
        (CylinderContainer(type="cylinder", radius=0.5, height=1.0, position=(0.5, 0.0, 0.5)), REVOLUTION),
    ],
    ids=["box", "cylinder"],
)
def test_keep_inside_puts_a_particle_in_the_wall_back_on_its_surface(container, kind):
    """The integration's keep-inside, compiled for one container kind: a particle 0.01 m into the
    wall (the box's floor at y = 0; the cylinder's side at radius 0.5, on a diagonal) moves back
    to 1e-4 thickness inside the surface and keeps only its velocity along it; particles inside the
    fluid region, or past the wall's thickness, are left as they are."""
    geometry, thickness = ContainerGeometry(container), 0.05
    if kind == BOX:
        into, normal, along = np.array([0.5, -0.01, 0.5]), np.array([0.0, -1.0, 0.0]), np.array([0.3, 0.0, 0.2])
    else:
        normal = np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0)  # a diagonal, where a box's φ would differ
        into, along = np.array([0.5, 0.5, 0.5]) + 0.51 * normal, np.array([-0.2, 0.3, 0.2])
    x = np.array([into, [0.5, 0.5, 0.5], into + 0.1 * normal])
    v = np.array([along + 2.0 * normal] * 3)
    out = wp.zeros(3, dtype=wp.spatial_vector, device="cpu")
    wp.launch(
        _keep_inside_each, 3,
        inputs=(geometry.shape("cpu"), wp.array(x, dtype=wp.vec3), wp.array(v, dtype=wp.vec3), thickness, out, kind),
        device="cpu",
    )  # fmt: skip
    xo, vo = out.numpy()[:, :3], out.numpy()[:, 3:]
    np.testing.assert_allclose(xo[0], into - (0.01 + 1.0e-4 * thickness) * normal, atol=2e-5)
    np.testing.assert_allclose(vo[0], along, atol=1e-3)
    np.testing.assert_allclose(xo[1:], x[1:], atol=1e-6)
    np.testing.assert_allclose(vo[1:], v[1:], atol=1e-6)


def test_a_block_gets_the_fluid_it_asks_for_within_half_a_spacing_a_face_and_says_so():
    """A 1.228 × 0.55 × 1.0 m column at Δx = 0.04 m: its counts rounded (31 × 14 × 25), the lattice
    centred in the box (each face within Δx/4), 2.8 % more water than asked, which the preflight
    says (above 1 %); a block of whole spacings gets exactly its volume and no warning."""
    from warpsph.preflight import preflight

    scene = {"name": "column", "device": "cpu", "particles": {"spacing": 0.04}, "time": {"end_time": 0.1},
             "fluid_blocks": [{"min": [0, 0, 0], "max": [1.228, 0.55, 1.0]}],
             "container": {"type": "box", "min": [0, 0, 0], "max": [3.22, 1.8, 1.0]}}  # fmt: skip
    plan = preflight(scene_from_dict(scene), None)
    x = plan.fluid.positions
    assert len(x) == 31 * 14 * 25
    low, high = x.min(axis=0) - 0.02, x.max(axis=0) + 0.02  # the lattice's faces: its outermost centres ± Δx/2
    assert np.all(np.abs(high - [1.228, 0.55, 1.0]) <= 0.01 + 1e-12) and np.all(np.abs(low) <= 0.01 + 1e-12)
    assert np.allclose(low + high, [1.228, 0.55, 1.0])  # centred
    amounts = plan.amounts
    assert amounts["volume_asked_m3"] == pytest.approx(1.228 * 0.55 * 1.0)
    assert amounts["volume_sampled_m3"] == pytest.approx(1.24 * 0.56 * 1.0)
    assert amounts["mass_sampled_kg"] == pytest.approx(1000.0 * amounts["volume_sampled_m3"])
    assert any("+2.8 %" in line and "multiples of particles.spacing" in line for line in plan.warnings)
    scene["fluid_blocks"][0]["max"] = [1.24, 0.56, 1.0]
    plan = preflight(scene_from_dict(scene), None)
    assert plan.amounts["volume_sampled_m3"] == pytest.approx(plan.amounts["volume_asked_m3"]) and not plan.warnings
