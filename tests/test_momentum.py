"""Without gravity and walls, pair forces are antisymmetric: total momentum stays constant."""

import numpy as np
import pytest

from warpsph.core.driver import Simulation
from warpsph.reader import scene_from_dict


def cloud_scene(**physics):
    return scene_from_dict(
        {
            "name": "cloud",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.01, 0.01, 0.01]}],
            "physics": {"gravity": [0, 0, 0], **physics},
            "time": {"end_time": 1.0},
        }
    )


@pytest.mark.parametrize(("solver", "surface_only"), [("wcsph", False), ("wcsph", True), ("dfsph", True)])
def test_momentum_of_a_random_cloud_is_conserved(solver, surface_only):
    """With surface_only (the default, Wang 2023's |n_i| > l), a pair acts when either particle is
    at the surface, from both sides alike; otherwise the pair forces would not cancel. DFSPH's
    solves change a pair's velocities by opposite amounts (Bender & Koschier 2017 eq. 11)."""
    scene = cloud_scene(
        solver=solver,
        viscosity=0.05,
        artificial_viscosity=0.1,
        surface_tension={"coefficient": 0.5, "surface_only": surface_only},
    )
    rng = np.random.default_rng(7)
    if solver == "dfsph":  # a jittered block: a uniform random cloud is a ten-fold overlap the solve blows apart
        x = np.stack(np.meshgrid(*[np.arange(12) * 0.01] * 3), axis=-1).reshape(-1, 3)
        x = x + rng.uniform(-0.002, 0.002, x.shape)
    else:
        x = rng.uniform(0.0, 0.08, (1500, 3))
    v = rng.normal(0.0, 0.3, (len(x), 3)) + [1.0, 0.0, 0.0]
    sim = Simulation(scene, x, v)
    p0 = sim.field("velocity").astype(np.float64).sum(axis=0)
    for _ in range(150):
        sim.substep(1.0)
    p1 = sim.field("velocity").astype(np.float64).sum(axis=0)
    order = np.argsort(sim.field("id"))  # rows are reordered by grid cell as the run goes
    moved = np.abs(sim.field("position")[order] - x).max()
    assert moved > 0.01  # the cloud really evolved
    assert np.abs(sim.field("acceleration")).max() > 1.0  # and forces acted
    if solver == "dfsph":
        assert sim.field("pressure").max() > 0.0  # and the pressure solve did
    assert np.linalg.norm(p1 - p0) / np.linalg.norm(p0) < 1e-5
