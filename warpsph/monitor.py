"""Health of a run, reduced on the device after every chunk of substeps (at most 64) and at every
frame. On trouble the run stops with one line naming the criterion, the step, the simulated time,
the offending particle and a remedy, instead of writing nonsense. Criteria: non-finite positions
or velocities; too many particles over the density bound; particles escaped from the container."""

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
    max_density: float,
    domain_lo: wp.vec3,
    domain_hi: wp.vec3,
    first_bad: wp.array(dtype=int),
    counts: wp.array(dtype=int),
    deviation: wp.array(dtype=float),
):
    """first_bad = (lowest non-finite row, lowest escaped row); counts[0] = rows over the density
    bound; deviation[0] = Σ |ρ/ρ0 − 1|."""
    i = wp.tid()
    xi = x[i]
    if not (wp.isfinite(xi) and wp.isfinite(v[i])):
        wp.atomic_min(first_bad, 0, i)
    elif (
        xi[0] < domain_lo[0]
        or xi[1] < domain_lo[1]
        or xi[2] < domain_lo[2]
        or xi[0] > domain_hi[0]
        or xi[1] > domain_hi[1]
        or xi[2] > domain_hi[2]
    ):
        wp.atomic_min(first_bad, 1, i)
    if density[i] > max_density:
        wp.atomic_add(counts, 0, 1)
    wp.atomic_add(deviation, 0, wp.abs(density[i] / rest_density - 1.0))


def domain(solver) -> tuple[np.ndarray, np.ndarray]:
    """Where particles may be: the container padded by ``monitor.domain_margin`` of its size."""
    container = getattr(solver, "container", None)
    if container is None:
        return np.full(3, -1e30), np.full(3, 1e30)
    lo, hi = container.bounds()
    pad = solver.scene.monitor.domain_margin * float(np.max(hi - lo))
    return lo - pad, hi + pad


def check_frame(solver) -> float:
    """Raise :class:`SimulationDiverged` if a criterion trips; return the mean |ρ/ρ0 − 1|."""
    n = solver.count
    if n == 0:
        return 0.0
    monitor = solver.scene.monitor
    rho0 = solver.params.rest_density
    lo, hi = domain(solver)
    with wp.ScopedDevice(solver.device):
        first_bad = wp.full(2, NO_PARTICLE, dtype=int)
        counts = wp.zeros(1, dtype=int)
        deviation = wp.zeros(1, dtype=float)
        inputs = (solver.x, solver.v, solver.density, rho0, monitor.max_density_ratio * rho0)
        wp.launch(diagnose, n, inputs=(*inputs, wp.vec3(*lo), wp.vec3(*hi)), outputs=(first_bad, counts, deviation))
    non_finite, escaped = (int(r) for r in first_bad.numpy())
    where = f"at step {solver.steps}, t = {solver.time:.6g} s"
    if non_finite != NO_PARTICLE:
        raise SimulationDiverged(
            "non_finite",
            f"particle {int(solver.ids.numpy()[non_finite])}: position or velocity is not finite {where}; "
            f"remedy: reduce time.cfl (now {solver.scene.time.cfl}) or time.max_dt",
        )
    over = int(counts.numpy()[0])
    if over > monitor.max_fraction * n:
        rho = solver.field("density")
        worst = int(np.argmax(rho))
        raise SimulationDiverged(
            "density",
            f"particle {int(solver.ids.numpy()[worst])}: ρ/ρ0 = {rho[worst] / rho0:.3g} and {over} of {n} particles "
            f"over {monitor.max_density_ratio:g} {where}; remedy: raise the sound speed or lower time.cfl",
        )
    if escaped != NO_PARTICLE:
        x = solver.field("position")[escaped]
        raise SimulationDiverged(
            "left_domain",
            f"particle {int(solver.ids.numpy()[escaped])} escaped to {np.round(x, 4).tolist()} m {where}; "
            "remedy: check the container and the fluid blocks, or lower time.cfl",
        )
    return float(np.float64(deviation.numpy()[0]) / n)
