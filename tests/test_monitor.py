"""The per-frame check catches a non-finite particle and names it."""

import numpy as np
import pytest

from warpsph.config import scene_from_dict
from warpsph.errors import SimulationDiverged
from warpsph.monitor import check_frame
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
    for _ in range(40):  # past a re-sort by cell, so rows and ids differ
        solver.substep(1.0)
    check_frame(solver)  # healthy: no error
    v = solver.field("velocity")
    row = 17
    v[row] = [np.nan, 0.0, 0.0]
    solver.v.assign(np.concatenate([v, solver.v.numpy()[solver.count :]]))
    with pytest.raises(SimulationDiverged, match=f"particle {solver.field('id')[row]} is not finite"):
        check_frame(solver)
