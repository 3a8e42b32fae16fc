"""Health of a run, reduced on the device after every chunk of substeps (at most 64) and at every
frame. On trouble the run stops with one line naming the criterion, the step, the simulated time,
the offending particle and a remedy, instead of writing nonsense.

Criteria, in the order they are tested:

- ``non_finite``: a position or velocity is NaN or Inf;
- ``cfl``: the Courant number Δt (c + |v|max)/Δx of the last substep is above ``monitor.max_courant``
  (only a fixed ``time.dt`` can get there: the adaptive step keeps it at ``time.cfl``);
- ``density``: more than ``monitor.max_fraction`` of the particles are over ``max_density_ratio`` ρ0;
- ``mechanical_energy``: the specific mechanical energy ē = mean(½|v|² + |g| height) grew by more than
  ``max_energy_gain`` × (|ē0| + ½(0.1 c)²) since the start, i.e. energy appeared from nowhere: the
  only budget is the initial energy plus the kinetic energy of the fluid moving at Mach 0.1 (what
  weakly compressible SPH can represent; surface tension's energy is far below it). Emitters are a
  source: the budget is re-based whenever particles were released (or left) since the last check;
- ``left_domain``: more than ``max_out_fraction`` of the particles are farther than ``domain_margin``
  container sizes outside the container. Fewer are "out" particles (a splash fallen out of an open
  bottle): the integrator leaves them at rest where they left, frames leave them out, the manifest
  counts them, and the other criteria and the density error are taken over the particles inside.
"""

from __future__ import annotations

import sys

import numpy as np
import warp as wp

from warpsph.core.boundaries import Domain, outside
from warpsph.errors import SimulationDiverged

NO_PARTICLE = wp.constant(2**31 - 1)
DEVIATION_SUM, ENERGY_SUM, PEAK_SPEED2 = 0, 1, 2  # slots of the monitor's own sums (not timestep's stats)


@wp.kernel(enable_backward=False)
def diagnose(
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=float),
    rest_density: float,
    max_density: float,
    gravity: wp.vec3,
    origin: wp.vec3,
    domain: Domain,
    first_bad: wp.array(dtype=int),
    counts: wp.array(dtype=int),
    sums: wp.array(dtype=float),
):
    """first_bad = (lowest non-finite row, lowest row out of the domain); counts = (rows over the
    density bound, rows out of the domain); over the rows inside, sums = (Σ |ρ/ρ0 − 1|,
    Σ (½|v|² − g·(x − origin)) in J/kg, max |v|² in m²/s²)."""
    i = wp.tid()
    xi = x[i]
    vi = v[i]
    if not (wp.isfinite(xi) and wp.isfinite(vi)):
        wp.atomic_min(first_bad, 0, i)
        return
    if outside(xi, domain):
        wp.atomic_min(first_bad, 1, i)
        wp.atomic_add(counts, 1, 1)
        return
    if density[i] > max_density:
        wp.atomic_add(counts, 0, 1)
    speed2 = wp.dot(vi, vi)
    wp.atomic_add(sums, DEVIATION_SUM, wp.abs(density[i] / rest_density - 1.0))
    wp.atomic_add(sums, ENERGY_SUM, 0.5 * speed2 - wp.dot(gravity, xi - origin))
    wp.atomic_max(sums, PEAK_SPEED2, speed2)


class HealthMonitor:
    """The run's monitor: call it after a chunk of substeps; it raises :class:`SimulationDiverged` if
    a criterion trips and returns the mean |ρ/ρ0 − 1| otherwise."""

    def __init__(self, solver):
        self.solver = solver
        self.config = solver.scene.monitor
        self.origin = solver.origin  # where potential energy is zero (m)
        self.out = 0  # particles out of the domain at the last check
        self.deviation = 0.0  # mean |ρ/ρ0 − 1| over the particles inside, at the last check
        # Full gravity even while it is ramped on: the ramp only lowers what gravity can release.
        self.gravity = np.asarray(solver.scene.physics.gravity, dtype=float)
        with wp.ScopedDevice(solver.device):
            self.first_bad = wp.empty(2, dtype=int)
            self.counts = wp.empty(2, dtype=int)
            self.sums = wp.empty(3, dtype=float)
        self.warnings: list[str] = []  # said once each, also written to the manifest
        self._at_max: dict[str, int] = {}  # steps whose solve stopped at its maximum, per solve
        self.energy0: float | None = None  # ē at the start, or at the last emission (J/kg)
        self.based_on = (-1, 0)  # (particles emitted, particles out) when the budget was based

    def state(self) -> dict:
        """What a checkpoint keeps of the monitor: its baselines and what it has said."""
        return {"out": self.out, "deviation": self.deviation, "energy0": self.energy0,
                "based_on": list(self.based_on), "at_max": self._at_max, "warnings": self.warnings}  # fmt: skip

    def restore(self, state: dict) -> None:
        self.out, self.deviation, self.energy0 = state["out"], state["deviation"], state["energy0"]
        self.based_on, self._at_max, self.warnings = tuple(state["based_on"]), state["at_max"], state["warnings"]

    def __call__(self) -> float:
        solver = self.solver
        state = solver.state
        n = state.count
        if n == 0:
            return 0.0
        cfg, rho0 = self.config, solver.params.rest_density
        self.first_bad.fill_(NO_PARTICLE)
        self.counts.zero_()
        self.sums.zero_()
        wp.launch(
            diagnose,
            n,
            inputs=(state.x, state.v, state.density, rho0, cfg.max_density_ratio * rho0, wp.vec3(*self.gravity),
                    wp.vec3(*self.origin), solver.domain),
            outputs=(self.first_bad, self.counts, self.sums),
            device=solver.device,
        )  # fmt: skip
        non_finite, escaped = (int(r) for r in self.first_bad.numpy())
        over, self.out = (int(c) for c in self.counts.numpy())
        deviation, energy, max_speed2 = (float(s) for s in self.sums.numpy())
        inside = max(n - self.out, 1)
        energy /= inside
        t, last_dt = (float(c) for c in solver.clock.numpy()[:2])
        where = f"at step {solver.steps}, t = {t:.6g} s"
        ids = state.ids
        if non_finite != NO_PARTICLE:
            raise SimulationDiverged(
                "non_finite",
                f"particle {int(ids.numpy()[non_finite])}: position or velocity is not finite {where}; "
                f"remedy: reduce time.cfl (now {solver.scene.time.cfl}) or time.max_dt",
            )
        self._check_courant(max_speed2, last_dt, where)
        if over > cfg.max_fraction * n:
            rho = solver.field("density")
            worst = int(np.argmax(rho))
            raise SimulationDiverged(
                "density",
                f"particle {int(ids.numpy()[worst])}: ρ/ρ0 = {rho[worst] / rho0:.3g} and {over} of {n} particles "
                f"over {cfg.max_density_ratio:g} {where}; remedy: {self._density_remedy()}",
            )
        self._check_solves()
        self._check_energy(energy, max_speed2, where)
        if self.out > cfg.max_out_fraction * n:
            x = solver.field("position")[escaped]
            raise SimulationDiverged(
                "left_domain",
                f"particle {int(ids.numpy()[escaped])} escaped to {np.round(x, 4).tolist()} m, and {self.out} of {n} "
                f"particles are out of the domain {where}; remedy: check the container and the fluid blocks, "
                "or lower time.cfl",
            )
        self.deviation = deviation / inside
        return self.deviation

    def _density_remedy(self) -> str:
        return self.solver.scheme.density_remedy

    def _check_solves(self) -> None:
        """Warn (once per solve, and again when it keeps happening) when an iterative pressure solve
        stopped at its maximum iterations above its tolerance."""
        for name, report in self.solver.scheme.report().items():
            count = report["steps_at_max_iterations"]
            if count > 2 * self._at_max.get(name, 0):
                self._at_max[name] = count
                line = (
                    f"{self.solver.scheme.name} {name} solve stopped at its {report['iterations_max']} iterations "
                    f"above its tolerance in {count} steps (last mean error {report['last_error']:.2g} ρ0) by step "
                    f"{self.solver.steps}; lower time.cfl or raise the solve's maximum iterations"
                )
                print(f"warning: {line}", file=sys.stderr)
                self.warnings.append(line)

    def fastest(self) -> int:
        """Id of the fastest particle."""
        v = self.solver.field("velocity")
        return int(self.solver.field("id")[int(np.argmax((v * v).sum(axis=1)))])

    def _check_courant(self, max_speed2: float, last_dt: float, where: str) -> None:
        solver, time = self.solver, self.solver.scene.time
        c, dx = solver.limits.sound_speed, solver.scene.particles.spacing
        dt = time.dt or last_dt
        speed = float(np.sqrt(max_speed2))
        courant = dt * (c + speed) / dx
        if courant > self.config.max_courant:
            safe = time.cfl * dx / (c + speed)
            raise SimulationDiverged(
                "cfl",
                f"particle {self.fastest()}: Courant number Δt (c + |v|)/Δx = {courant:.3g} > monitor.max_courant "
                f"{self.config.max_courant:g} (Δt = {dt:.3g} s, |v| = {speed:.3g} m/s, c = {c:g} m/s) {where}; "
                f"remedy: set time.dt ≤ {safe:.3g} s or remove it (adaptive step)",
            )

    def _check_energy(self, energy: float, max_speed2: float, where: str) -> None:
        solver = self.solver
        if self.energy0 is None or (solver.emitted, self.out) != self.based_on:  # particles came or went
            self.energy0, self.based_on = energy, (solver.emitted, self.out)
            return
        budget = abs(self.energy0) + 0.5 * (0.1 * solver.params.sound_speed) ** 2
        gain = energy - self.energy0
        if gain > self.config.max_energy_gain * budget:
            raise SimulationDiverged(
                "mechanical_energy",
                f"particle {self.fastest()} (|v| = {np.sqrt(max_speed2):.3g} m/s): mechanical energy grew by "
                f"{gain:.3g} J/kg, {gain / budget:.3g}× the budget {budget:.3g} J/kg (start + Mach 0.1) with no source "
                f"{where}; remedy: lower time.cfl or time.max_dt, or raise physics.artificial_viscosity",
            )
