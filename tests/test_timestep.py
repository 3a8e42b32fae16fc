"""The time step's inputs: the largest speed and acceleration of all particles."""

import numpy as np

from warpsph.core.driver import Simulation
from warpsph.core.terms import BLOCK
from warpsph.reader import scene_from_dict
from warpsph.timestep import MAX_ACCEL2, MAX_SPEED2


def test_the_recorded_maxima_are_those_of_every_particle():
    """|v|²max and |a|²max, tile maxima over blocks launched whole, are the largest of all particles'
    for a count that is not a whole number of blocks, wherever the fastest particle sits."""
    scene = scene_from_dict(
        {
            "name": "maxima",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.05, 0.05, 0.05]}],
            "time": {"end_time": 1.0},
        }
    )
    rng = np.random.default_rng(1)
    n = BLOCK + 45
    for fastest in (0, BLOCK - 1, BLOCK, n - 1):
        x = rng.uniform(0, 0.08, (n, 3))
        v = rng.normal(0, 0.1, (n, 3))
        v[fastest] = [3.0, -2.0, 1.0]
        sim = Simulation(scene, x, v)
        sim.substep(1.0)  # builds the lists
        sim.stats.zero_()
        sim.scheme.accelerations(sim)
        a = sim.field("acceleration")
        np.testing.assert_allclose(sim.stats.numpy()[MAX_ACCEL2], (a * a).sum(1).max(), rtol=1e-6)
        sim.substep(1.0)
        v_after = sim.field("velocity")
        np.testing.assert_allclose(sim.stats.numpy()[MAX_SPEED2], (v_after * v_after).sum(1).max(), rtol=1e-6)
