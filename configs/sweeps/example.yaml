# Four coarse dam breaks (a/10, 0.1 s): viscosity × artificial viscosity. A few minutes on 2 cores.
name: example
base: ../stress/base.yaml
set: {time.end_time: 0.1}
grid:
  physics.viscosity: [0.0, 1.0e-3]
  physics.artificial_viscosity: [0.02, 0.05]
