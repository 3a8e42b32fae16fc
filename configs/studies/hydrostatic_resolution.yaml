# Hydrostatic tank at three spacings: interior pressure error against ρ0 g depth (L2, relative to ρ0 g H),
# sampled by probes at least one support radius inside the fluid (so not coarser than Δx = 0.01 m);
# WCSPH (continuity and summation density, continuity with Fourtakas 2019 density diffusion) and DFSPH.
name: hydrostatic_resolution
scene: ../hydrostatic.yaml
metric: hydrostatic
set: {time.fps: 100}   # probes averaged over 25 frames of the last 0.25 s (acoustic period 4H/c ≈ 32 ms)
curves:
  continuity: {}
  summation: {physics.density: summation}
  dfsph: {physics.solver: dfsph, physics.density: summation}
  diffusion: {physics.density_diffusion: {model: fourtakas2019}}   # continuity with δ-SPH
vary:
  particles.spacing: [0.01, 0.00625, 0.005]   # each divides the tank's 5 cm width
