# The case the peers' numbers in issue 15 were measured on: Martin & Moyce column a = 0.1 m × 0.2 m
# in a slab 0.05 m deep with front and back walls (box 0.6 × 0.3 × 0.05 m), water viscosity, to
# t = 0.25 s, at a/Δx = 10 / 20 / 40, WCSPH (Tait, c = 20 m/s) and DFSPH on the same core. The
# dashed lines are SPlisHSPlasH 2.16 with Akinci walls, measured on a 2-core machine by an earlier
# session (issue 15's table), not in this run.
name: dam_break_peer
scene: ../dam_break_slab.yaml
metric: dam_break_front
reference: martin_moyce
set: {time.fps: 100, physics.artificial_viscosity: 0.0, output.fields: [velocity]}
curves:
  wcsph_c20: {physics.artificial_viscosity: 0.02}
  dfsph: {physics.solver: dfsph}
vary:
  particles.spacing: [0.01, 0.005, 0.0025]
peers:
  "SPlisHSPlasH 2.16 WCSPH, 2 cores, issue 15": [[0.61, 0.17], [8.5, 0.10], [157.0, 0.099]]
  "SPlisHSPlasH 2.16 DFSPH, 2 cores, issue 15": [[0.21, 0.032], [3.5, 0.034], [59.0, 0.027]]
  # re-run on this machine (commit c5a063d, Akinci walls, ν = 1e-6, its CFL step, fluid filling
  # [0, a], one thread), measured with this project's front metric; simulate time = its SimStep sum
  "SPlisHSPlasH 2.16 DFSPH, re-run here, 1 thread": [[0.73, 0.1032], [13.1, 0.0741], [307.0, 0.0250]]
