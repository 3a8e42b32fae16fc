# A cube of water without gravity pulls itself into a sphere by Akinci et al. 2013 surface
# tension (cohesion + curvature, on surface particles |n| > 0.3 as in Wang 2023).
name: droplet
particles:
  spacing: 0.002
fluid_blocks:
  - min: [-0.012, -0.012, -0.012]
    max: [0.012, 0.012, 0.012]
physics:
  eos: {type: tait, speed_of_sound: 5.0}
  viscosity: 0.02
  artificial_viscosity: 0.05
  surface_tension: {coefficient: 2.0, surface_threshold: 0.3, surface_only: true}
  gravity: [0.0, 0.0, 0.0]
time:
  end_time: 0.5
  fps: 30
color: {space: position, scale: 0.012}
output:
  fields: [velocity, density, color]
