"""Schemes and boundary models behind interfaces (issue 32): each registered one meets its protocol
and runs in the driver; a toy scheme and a toy boundary model plug in by their own file and a
registry entry alone; pairs that make no sense are refused in one line that says why."""

import numpy as np
import pytest

from warpsph import registry
from warpsph.core.interfaces import BoundaryModel, Scheme
from warpsph.errors import ConfigError
from warpsph.reader import scene_from_dict
from warpsph.run import build_solver


def members(protocol) -> set[str]:
    return {n for n in protocol.__dict__ if not n.startswith("_")} | set(protocol.__annotations__)


def tank(hydrostatic: bool = False, **physics) -> dict:
    return {
        "name": "s", "device": "cpu", "particles": {"spacing": 0.02},
        "fluid_blocks": [{"min": [0, 0, 0], "max": [0.1, 0.1, 0.1], "hydrostatic": hydrostatic}],
        "container": {"type": "box", "min": [0, 0, 0], "max": [0.2, 0.2, 0.2]},
        "physics": physics, "time": {"end_time": 0.01},
    }  # fmt: skip


@pytest.mark.parametrize("solver", list(registry.SCHEMES))
def test_each_scheme_meets_the_protocol_and_runs_in_the_driver(solver):
    cls = registry.scheme(solver)
    assert cls.name == solver
    assert {"name", "SCALARS", "sound_speed", "density_remedy", "device_arrays", "create", "accelerations",
            "correct", "report"} <= members(Scheme)  # fmt: skip
    assert all(hasattr(cls, member) for member in members(Scheme))
    sim = build_solver(scene_from_dict(tank(solver=solver)))
    assert isinstance(sim.scheme, cls)
    sim.advance_to(0.005)
    assert sim.steps > 0 and np.isfinite(sim.field("position")).all()
    assert set(sim.scheme.report()) <= {"density", "divergence"}


@pytest.mark.parametrize("name", list(registry.BOUNDARIES))
def test_each_boundary_model_meets_the_protocol(name):
    cls = registry.boundary(name)
    assert cls.name == name
    model = cls.create(10, "cpu")
    assert all(hasattr(model, member) for member in members(BoundaryModel))
    assert model.sums.shape[0] == (10 if cls.pressure_share is not None else 1)


def test_a_toy_scheme_is_its_own_file_and_a_registry_entry(monkeypatch):
    """tests/toy_scheme.py has no pressure: a block with no container falls freely, v = g t."""
    scene = {**tank(solver="freefall"), "container": None, "time": {"end_time": 0.1}}
    with pytest.raises(ConfigError, match="solver 'freefall' is none of wcsph, dfsph"):
        scene_from_dict(scene)
    monkeypatch.setitem(registry.SCHEMES, "freefall", "tests.toy_scheme:FreeFall")
    monkeypatch.setitem(registry.DEFAULT_BOUNDARY, "freefall", "akinci2012")
    sim = build_solver(scene_from_dict(scene))
    y0 = sim.field("position")[np.argsort(sim.field("id")), 1]
    sim.advance_to(0.1)
    order = np.argsort(sim.field("id"))
    v, y = sim.field("velocity")[order], sim.field("position")[order, 1]
    np.testing.assert_allclose(v[:, 1], -9.81 * 0.1, rtol=1e-5)
    np.testing.assert_allclose(v[:, [0, 2]], 0.0, atol=1e-6)
    fallen = y0 - y  # a block falls as one
    assert np.ptp(fallen) < 1e-6 and abs(fallen.mean() / (0.5 * 9.81 * 0.1**2) - 1.0) < 0.05


def test_a_toy_boundary_model_is_its_own_file_and_a_registry_entry(monkeypatch):
    """tests/toy_boundary.py mirrors the fluid's pressure into the walls: after the same first step,
    only rows with a wall particle within h feel a different force, and near the floor it pushes
    up harder than Akinci 2012's one-sided wall (a column at ρ0 g d from the start, so that there
    is a pressure to mirror)."""
    with pytest.raises(ConfigError, match="boundary 'mirror' is none of adami2012, akinci2012"):
        scene_from_dict(tank(boundary="mirror"))
    monkeypatch.setitem(registry.BOUNDARIES, "mirror", "tests.toy_boundary:Mirror")
    fields = {}
    for name in ("akinci2012", "mirror"):
        sim = build_solver(scene_from_dict(tank(True, boundary=name, density="continuity")))
        start = sim.field("position")[np.argsort(sim.field("id"))]
        sim.substep(1.0)
        order = np.argsort(sim.field("id"))
        fields[name] = {"start": start, **{k: sim.field(k)[order] for k in ("pressure", "acceleration")}}
    walls = sim.walls.x.numpy()
    x, p = fields["mirror"]["start"], fields["mirror"]["pressure"]
    assert np.array_equal(x, fields["akinci2012"]["start"]) and np.array_equal(p, fields["akinci2012"]["pressure"])
    near = np.linalg.norm(x[:, None] - walls[None], axis=-1).min(axis=1) < sim.scene.particles.support_radius
    more = fields["mirror"]["acceleration"] - fields["akinci2012"]["acceleration"]
    assert near.any() and not near.all()
    assert np.all(more[~near] == 0.0)
    pushed = near & (p > 0.0)
    assert np.all(np.abs(more[pushed]).max(axis=1) > 0.0)
    floor = pushed & (x[:, 1] < 0.02) & (np.abs(x[:, 0] - 0.05) < 0.03) & (np.abs(x[:, 2] - 0.05) < 0.03)
    assert floor.any() and np.all(more[floor, 1] > 0.0)


def test_a_pair_that_makes_no_sense_is_refused_in_one_line_saying_why():
    with pytest.raises(ConfigError) as refused:
        scene_from_dict(tank(solver="dfsph", boundary="adami2012"))
    message = str(refused.value)
    assert "\n" not in message and "boundary adami2012 does not pair with solver dfsph" in message
    assert "use physics.boundary: akinci2012" in message
    with pytest.raises(
        ConfigError, match="physics.boundary: a boundary model is how walls push; the scene has no container"
    ):
        scene_from_dict({**tank(boundary="akinci2012"), "container": None})
