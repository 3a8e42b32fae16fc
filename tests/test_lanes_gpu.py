"""A GPU's passes at several threads a row (small counts) against one thread a row: the same
densities, pressures and accelerations to round-off. Runs where Warp sees a CUDA device (the
benchmark machines); CI's CPU skips it, and its lanes cannot share sums (``NeighborSearch.lanes``)."""

import numpy as np
import pytest
import warp as wp

from warpsph.config import scene_from_dict
from warpsph.core import neighbors
from warpsph.run import build_solver

pytestmark = pytest.mark.skipif(not wp.is_cuda_available(), reason="needs a CUDA device")


def scene(solver: str):
    physics = {"solver": solver, "viscosity": 1e-3, "artificial_viscosity": 0.02,
               "surface_tension": {"coefficient": 0.05}, "wall_friction": 0.1}  # fmt: skip
    return scene_from_dict(
        {
            "name": "lanes",
            "device": "cuda:0",
            "particles": {"spacing": 0.01, "support_factor": 2.0},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.17, 0.23, 0.13]}],
            "container": {"type": "box", "min": [0, 0, 0], "max": [0.2, 0.4, 0.2]},
            "physics": physics,
            "time": {"end_time": 1.0, "max_dt": 1e-4},
            "color": None,
            "output": {"fields": ["velocity"]},
        }
    )


@pytest.mark.parametrize("solver", ["wcsph", "dfsph"])
def test_several_threads_a_row_give_one_threads_fields(solver, monkeypatch):
    fields = {}
    for rows_per_sm in (0, 10**6):  # one thread a row, then SMALL_COUNT_LANES
        monkeypatch.setattr(neighbors, "SMALL_COUNT_ROWS_PER_SM", rows_per_sm)
        sim = build_solver(scene(solver))
        assert sim.neighbors.lanes(sim.count) == (1 if rows_per_sm == 0 else neighbors.SMALL_COUNT_LANES)
        for _ in range(3):
            sim.substep(1.0)
        fields[rows_per_sm] = {k: sim.field(k) for k in ("id", "density", "pressure", "acceleration", "position")}
        c2 = sim.params.eos_stiffness * sim.params.eos_gamma / sim.params.rest_density  # Tait dp/dρ at ρ0
    one, several = fields[0], fields[10**6]
    np.testing.assert_array_equal(one["id"], several["id"])
    # sums in another order over three substeps: ρ to ten float32 steps at ρ0 (an H200 gave five), p
    # to dp/dρ times that (Tait's c² turns one step of ρ into 0.05 Pa here), accelerations and
    # positions to 1e-4 of their largest
    drho = 10 * np.spacing(np.float32(sim.params.rest_density))
    np.testing.assert_allclose(several["density"], one["density"], rtol=0, atol=drho)
    np.testing.assert_allclose(several["pressure"], one["pressure"], rtol=0, atol=c2 * drho)
    for name in ("acceleration", "position"):
        np.testing.assert_allclose(several[name], one[name], rtol=0, atol=1e-4 * np.abs(one[name]).max(), err_msg=name)
    assert np.abs(one["acceleration"]).max() > 1.0  # the walls and the surface push: not a fluid at rest
