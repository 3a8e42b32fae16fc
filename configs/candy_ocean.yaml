# Wang 2023, "3D Particle-Based Fluid Simulation and Rendering": liquid poured into a slightly
# tilted bottle, coloured by velocity (Algorithm 1: hue = direction of (v_x, v_y), saturation =
# (|v|/scale)²). The main job: simulates and renders PNG frames and an MP4 in a few minutes on a
# 2-core CPU. Scale it up on a GPU, e.g. --set particles.spacing=0.001 --device cuda:0.
name: candy_ocean
particles:
  spacing: 0.004            # m; the neck is 7 particles across
  support_factor: 2.0
container:
  type: bottle
  body_radius: 0.035
  body_height: 0.08
  shoulder_height: 0.025
  neck_radius: 0.014
  neck_height: 0.03
  rotation_deg: [0.0, 0.0, 12.0]    # slightly tilted
emitters:
  - position: [-0.0285, 0.17, 0.0]   # above the mouth
    direction: [0.0, -1.0, 0.0]
    flow_rate: 1.5e-4                # m³/s
    speed: 1.2                       # m/s
    start_time: 0.0
    end_time: 1.2
physics:
  # DFSPH: the pour simulates in 0.67× WCSPH's time here (39 s against 58 s on a 2-core CPU, 2,218
  # steps against 27,201); configs/candy_ocean_mueller2003.yaml is the paper's own WCSPH
  solver: dfsph
  rest_density: 1000.0
  eos: {type: tait, speed_of_sound: 25.0, gamma: 7.0}   # DFSPH: only c, of the artificial viscosity and energy budget
  viscosity: 1.0e-3
  artificial_viscosity: 0.03
  gravity: [0.0, -9.81, 0.0]
time:
  end_time: 1.6
  fps: 30
  cfl: 0.4
color: {space: velocity, scale: 0.25, exponent: 2.0}   # m/s: the pool keeps its colours while it moves
output:
  fields: [velocity, color]
  surface: {cell_size: 0.5, iso_level: 0.6, smoothing_iterations: 10}   # splashsurf, per frame
  render: {size: [1280, 720], color: velocity, style: surface}
