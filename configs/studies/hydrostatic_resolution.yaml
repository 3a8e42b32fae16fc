# Hydrostatic tank at three spacings: interior pressure error against ρ0 g depth (L2, relative to ρ0 g H).
name: hydrostatic_resolution
scene: ../hydrostatic.yaml
metric: hydrostatic
curves:
  continuity: {}
  summation: {physics.density: summation}
vary:
  particles.spacing: [0.02, 0.01, 0.0066667]
