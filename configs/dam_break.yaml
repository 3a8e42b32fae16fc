# Martin & Moyce (1952) dam break, column a × 2a (n² = 2), a = 2.25 in = 0.05715 m, in a thin
# slab (quasi-2D, free-slip front and back walls). The surge front reaches Z = x/a = 3.5 at about
# T = t √(2g/a) = 2.9, t ≈ 0.16 s.
name: dam_break
particles:
  spacing: 0.0028575        # a / 20 (m)
  support_factor: 2.0
fluid_blocks:
  - min: [0.0, 0.0, 0.0]
    max: [0.05715, 0.1143, 0.0142875]   # a × 2a × 5 Δx
container:
  type: box
  min: [0.0, 0.0, 0.0]
  max: [0.4, 0.17145, 0.0142875]        # 7a long, 3a high
physics:
  rest_density: 1000.0
  eos: {type: tait, speed_of_sound: 20.0, gamma: 7.0}   # ≈ 13 × √(2 g · 2a)
  viscosity: 1.0e-3                                    # water (Pa·s)
  artificial_viscosity: 0.02
  gravity: [0.0, -9.81, 0.0]
time:
  end_time: 0.25
  fps: 60
  cfl: 0.4
color: {space: velocity, scale: 1.5, exponent: 2.0}
output:
  fields: [velocity, density, pressure, color]
