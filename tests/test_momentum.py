"""Without gravity and walls, pair forces are antisymmetric: total momentum stays constant."""

import numpy as np
import pytest

from warpsph.config import scene_from_dict
from warpsph.core.driver import Simulation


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


@pytest.mark.parametrize("surface_only", [False, True])
def test_momentum_of_a_random_cloud_is_conserved(surface_only):
    """With surface_only (the default, Wang 2023's |n_i| > l), a pair acts when either particle is
    at the surface, from both sides alike; otherwise the pair forces would not cancel."""
    scene = cloud_scene(
        viscosity=0.05,
        artificial_viscosity=0.1,
        surface_tension={"coefficient": 0.5, "surface_only": surface_only},
    )
    rng = np.random.default_rng(7)
    x = rng.uniform(0.0, 0.08, (1500, 3))
    v = rng.normal(0.0, 0.3, (1500, 3)) + [1.0, 0.0, 0.0]
    solver = Simulation(scene, x, v)
    p0 = solver.field("velocity").astype(np.float64).sum(axis=0)
    for _ in range(150):
        solver.substep(1.0)
    p1 = solver.field("velocity").astype(np.float64).sum(axis=0)
    order = np.argsort(solver.field("id"))  # rows are reordered by grid cell as the run goes
    moved = np.abs(solver.field("position")[order] - x).max()
    assert moved > 0.01  # the cloud really evolved
    assert np.abs(solver.field("acceleration")).max() > 1.0  # and forces acted
    assert np.linalg.norm(p1 - p0) / np.linalg.norm(p0) < 1e-5
