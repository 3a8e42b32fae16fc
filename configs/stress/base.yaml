# Small dam break (a/10, 0.1 s) that the stress cases change one thing at a time.
extends: ../dam_break.yaml
name: stress_base
particles: {spacing: 0.005715}
fluid_blocks:
  - min: [0.0, 0.0, 0.0]
    max: [0.05715, 0.1143, 0.017145]
container:
  type: box
  min: [0.0, 0.0, 0.0]
  max: [0.4, 0.17145, 0.017145]
time: {end_time: 0.1, fps: 50}
output: {formats: [npz], fields: [velocity, density, pressure]}
