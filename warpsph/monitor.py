"""Per-frame health of a run, reduced on the device: non-finite particles and the density error."""

from __future__ import annotations

import numpy as np
import warp as wp

from warpsph.errors import SimulationDiverged

NO_PARTICLE = wp.constant(2**31 - 1)


@wp.kernel(enable_backward=False)
def diagnose(
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=float),
    rest_density: float,
    first_bad: wp.array(dtype=int),
    deviation: wp.array(dtype=float),
):
    """first_bad[0] = lowest row with a non-finite position or velocity; deviation[0] = Σ |ρ/ρ0 − 1|."""
    i = wp.tid()
    finite = wp.isfinite(x[i]) and wp.isfinite(v[i])
    if not finite:
        wp.atomic_min(first_bad, 0, i)
    wp.atomic_add(deviation, 0, wp.abs(density[i] / rest_density - 1.0))


def check_frame(solver) -> float:
    """Raise :class:`SimulationDiverged` on NaN/Inf; return the mean |ρ/ρ0 − 1| of the particles."""
    n = solver.count
    if n == 0:
        return 0.0
    with wp.ScopedDevice(solver.device):
        first_bad = wp.full(1, NO_PARTICLE, dtype=int)
        deviation = wp.zeros(1, dtype=float)
        inputs = (solver.x, solver.v, solver.density, solver.params.rest_density)
        wp.launch(diagnose, n, inputs=inputs, outputs=(first_bad, deviation))
    row = int(first_bad.numpy()[0])
    if row != NO_PARTICLE:
        particle = int(solver.ids.numpy()[row])
        raise SimulationDiverged(
            "non_finite",
            f"position or velocity of particle {particle} is not finite at t = {solver.time:.6g} s "
            f"(step {solver.steps}); reduce time.cfl or time.max_dt",
        )
    return float(np.float64(deviation.numpy()[0]) / n)
