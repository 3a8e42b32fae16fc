# The load on a tank's side wall against the hydrostatic thrust rho0 g H^2 w / 2 (data/hydrostatic_thrust.csv),
# measured as a load cell would: a force probe on the wall at x = 0 above the floor (its region), its
# time mean over the last half second of a tank started at rho0 g d and settled for 1 s; WCSPH with the
# scene's Fourtakas 2019 density diffusion and DFSPH (Akinci walls), at two spacings.
name: hydrostatic_thrust
scene: ../hydrostatic.yaml
metric: probe
probe: {column: wall_x, reference: data/hydrostatic_thrust.csv, window: [0.5, 1.0], reduce: mean}
set:
  fluid_blocks.0.hydrostatic: true
  physics.gravity_ramp_time: 0.0
  time.fps: 5
  probes: [{name: wall, type: force, target: walls, position: [0.0, 0.0, 0.0], rate: 1000,
            region: {min: [-1.0, 0.0, -1.0], max: [0.0, 1.0, 1.0]}}]
curves:
  wcsph: {}
  dfsph: {physics.solver: dfsph, physics.density: summation, physics.density_diffusion: null}
vary:
  particles.spacing: [0.01, 0.005]   # each divides the tank's 5 cm width and the column's 12 cm
