# Martin & Moyce dam break refined to a/120 (115,200 particles) on a GPU: does the front converge, and
# to what? Same slab (four particles thick at every spacing, periodic across its depth) and curves as
# dam_break_resolution.yaml:
# free-slip walls, and walls with friction (Akinci 2012 eq. 11, α_w = 0.02), both at c = 20 m/s.
# study.csv adds, per run: the error against Koshizuka & Oka, the constant release delay ΔT that best
# aligns the front with Martin & Moyce and the error left after it, and the difference from the
# finest run of the curve (discretisation error alone).
name: dam_break_convergence
scene: ../dam_break.yaml
metric: dam_break_front
reference: martin_moyce
set: {time.end_time: 0.2, time.fps: 100, periodic: [z]}
curves:
  free_slip_c20: {}
  friction_c20: {physics.wall_friction: 0.02}
vary:
  particles.spacing: [0.005715, 0.0028575, 0.00142875, 0.0009525, 0.000714375, 0.00047625]
  fluid_blocks.0.max: [[0.05715, 0.1143, 0.02286], [0.05715, 0.1143, 0.01143], [0.05715, 0.1143, 0.005715], [0.05715, 0.1143, 0.00381], [0.05715, 0.1143, 0.0028575], [0.05715, 0.1143, 0.001905]]
  container.max: [[0.4, 0.17145, 0.02286], [0.4, 0.17145, 0.01143], [0.4, 0.17145, 0.005715], [0.4, 0.17145, 0.00381], [0.4, 0.17145, 0.0028575], [0.4, 0.17145, 0.001905]]
