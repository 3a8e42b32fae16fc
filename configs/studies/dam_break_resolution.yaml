# Martin & Moyce dam break at five particle spacings (a/10 … a/40), in a quasi-2D slab four
# particles thick and periodic across its depth (z): no front and back walls to slow it or to
# carry friction, so the curves are convergence studies. Against wall time. Curves: free-slip walls
# at c = 20 m/s, the same at c = 40 m/s, and walls with friction (Akinci 2012 eq. 11, α_w = 0.02;
# the floor and the back wall only).
name: dam_break_resolution
scene: ../dam_break.yaml
metric: dam_break_front
reference: martin_moyce
set: {time.end_time: 0.2, time.fps: 100, periodic: [z]}
curves:
  free_slip_c20: {}
  free_slip_c40: {physics.eos.speed_of_sound: 40.0}
  friction_c20: {physics.wall_friction: 0.02}
vary:
  particles.spacing: [0.005715, 0.00381, 0.0028575, 0.001905, 0.00142875]
  fluid_blocks.0.max: [[0.05715, 0.1143, 0.02286], [0.05715, 0.1143, 0.01524], [0.05715, 0.1143, 0.01143], [0.05715, 0.1143, 0.00762], [0.05715, 0.1143, 0.005715]]
  container.max: [[0.4, 0.17145, 0.02286], [0.4, 0.17145, 0.01524], [0.4, 0.17145, 0.01143], [0.4, 0.17145, 0.00762], [0.4, 0.17145, 0.005715]]
