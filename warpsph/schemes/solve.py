"""The control of an iterative solve that runs on the device (``wp.capture_while``): when it stops
(a mean error against a tolerance, fewest and most iterations), its Chebyshev weights (Golub &
Varga 1961; Wang 2015 eq. 12), its scratch and its counters. DFSPH's two solves use it; so would
an IISPH pressure solve or an implicit viscosity solve: a scheme supplies the residual and the
update, this module decides when to stop."""

from __future__ import annotations

import warp as wp

# a solve's first iterations that are plain Jacobi before the Chebyshev weights
CHEBYSHEV_START = wp.constant(3)
# the solves' error is summed into this many slots on a GPU, a particle's into slot i mod ERROR_SLOTS
# (one address taking every compressed particle's atomic add serialises them); on the CPU, whose
# threads run in order, into one
ERROR_SLOTS = wp.constant(256)
# the slots of a solve's totals on the device: iterations summed, most in one step, steps that hit
# the maximum, steps solved
ITERATIONS, MOST, AT_MAXIMUM, SOLVES = 0, 1, 2, 3


@wp.struct
class SolveControl:
    """When one solve stops: mean error ≤ tolerance (kg/m³) after ≥ fewest iterations, or at most;
    ``chebyshev``: the spectral radius ρ its Chebyshev weights assume (0: none)."""

    tolerance: float
    fewest: int
    most: int
    chebyshev: float


@wp.kernel(enable_backward=False)
def begin_solve(clock: wp.array(dtype=wp.float64), divergence: int, iteration: wp.array(dtype=int),
                go: wp.array(dtype=int), weight: wp.array(dtype=float)):  # fmt: skip
    """Start a solve (its Chebyshev weight 1), unless the step takes no time: a captured chunk has a
    fixed number of substeps, and those after the frame's end has been reached (Δt = 0) must leave
    v as it is (the divergence solve runs before the step's Δt is chosen: idle when t has reached
    t_end)."""
    iteration[0] = 0
    weight[0] = 1.0
    idle = clock[1] == wp.float64(0.0)
    if divergence != 0:
        idle = clock[0] >= clock[2]
    go[0] = int(not idle)


@wp.kernel(enable_backward=False)
def warm_start(fraction: float, go: wp.array(dtype=int), kappa: wp.array(dtype=float)):
    """κ_i ← fraction × the last step's κ_i, the solve's start (nothing in an idle step)."""
    i = wp.tid()
    if go[0] != 0:
        kappa[i] = fraction * kappa[i]


@wp.kernel(enable_backward=False)
def decide(
    error: wp.array(dtype=float),
    count: int,
    control: SolveControl,
    iteration: wp.array(dtype=int),
    go: wp.array(dtype=int),
    totals: wp.array(dtype=int),
    last_error: wp.array(dtype=float),
    weight: wp.array(dtype=float),
):
    """After an iteration: the mean error from the partial sums in ``error``'s slots (then
    zeroed); go on while it < fewest, or the mean error is above the tolerance and
    it < most; on stopping, add the step's iterations to the totals. The next iteration's
    Chebyshev weight (Wang 2015 eq. 12, from iteration ``CHEBYSHEV_START``): 2/(2 − ρ²), then
    4/(4 − ρ² w); 1 throughout for ρ = 0."""
    it = iteration[0] + 1
    iteration[0] = it
    rho2 = control.chebyshev * control.chebyshev
    if it == CHEBYSHEV_START:
        weight[0] = 2.0 / (2.0 - rho2)
    elif it > CHEBYSHEV_START:
        weight[0] = 4.0 / (4.0 - rho2 * weight[0])
    total = float(0.0)
    for slot in range(error.shape[0]):
        total += error[slot]
        error[slot] = 0.0
    mean = total / float(wp.max(count, 1))
    more = it < control.most and (it < control.fewest or mean > control.tolerance)
    go[0] = int(more)
    if not more:
        totals[ITERATIONS] += it
        totals[MOST] = wp.max(totals[MOST], it)
        totals[SOLVES] += 1
        if mean > control.tolerance:
            totals[AT_MAXIMUM] += 1
        last_error[0] = mean


class IterativeSolve:
    """One iterative solve: its control, its unknown (``kappa``, carried by the state), its
    residual kernel, and its device scratch and counters."""

    def __init__(self, name: str, kappa: wp.array, control: SolveControl, capacity: int, device, residual,
                 half: bool):  # fmt: skip
        self.name, self.kappa, self.control, self.residual = name, kappa, control, residual
        with wp.ScopedDevice(device):
            self.delta = wp.zeros(capacity, dtype=float)
            self.previous = wp.zeros(capacity, dtype=float)
            self.weight = wp.ones(1, dtype=float)
            self.error = wp.zeros(1 if half else ERROR_SLOTS, dtype=float)  # the error's partial sums
            self.last_error = wp.zeros(1, dtype=float)
            self.iteration = wp.zeros(1, dtype=int)
            self.go = wp.zeros(1, dtype=int)
            self.totals = wp.zeros(4, dtype=int)

    def report(self, scale: float) -> dict:
        """Iterations per step since the start (mean and most), the steps that stopped at the
        maximum, and the last step's mean error divided by ``scale`` (e.g. ρ0: a fraction)."""
        totals = self.totals.numpy()
        solves = max(int(totals[SOLVES]), 1)
        return {
            "iterations_mean": float(totals[ITERATIONS]) / solves,
            "iterations_max": int(totals[MOST]),
            "steps_at_max_iterations": int(totals[AT_MAXIMUM]),
            "last_error": float(self.last_error.numpy()[0]) / scale,
        }
