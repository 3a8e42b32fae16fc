# The dam break that the peers' numbers are measured on (issues 14 and 15): Martin & Moyce column
# a × 2a, a = 0.1 m, in a slab 0.05 m deep, box 0.6 × 0.3 × 0.05 m, spacing a/20 = 0.005 m, Tait
# c = 20 m/s, to t = 0.25 s: 8,000 fluid particles. The slab's front and back walls are walls here;
# `--set periodic=[z]` makes z periodic instead (no front and back walls).
name: dam_break_slab
particles:
  spacing: 0.005
  support_factor: 2.0
fluid_blocks:
  - min: [0.0, 0.0, 0.0]
    max: [0.1, 0.2, 0.05]
container:
  type: box
  min: [0.0, 0.0, 0.0]
  max: [0.6, 0.3, 0.05]
physics:
  rest_density: 1000.0
  eos: {type: tait, speed_of_sound: 20.0, gamma: 7.0}
  viscosity: 1.0e-3
  artificial_viscosity: 0.02
time:
  end_time: 0.25
  fps: 60
color: {space: velocity, scale: 2.0, exponent: 2.0}
output:
  formats: [npz]
  fields: [velocity]
