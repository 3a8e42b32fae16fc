# Water sloshing in a closed octagonal tank read from a mesh file (configs/meshes/tank.obj,
# written by configs/meshes/make_tank.py), tilted by 10°: a wp.Mesh gives the walls' signed distance.
name: mesh_tank
particles:
  spacing: 0.006
container:
  type: mesh
  path: meshes/tank.obj
  rotation_deg: [10.0, 0.0, 0.0]
fluid_blocks:
  - min: [-0.03, 0.012, -0.03]
    max: [0.03, 0.048, 0.03]   # six spacings high
    velocity: [0.5, 0.0, 0.0]
physics:
  eos: {type: tait, speed_of_sound: 20.0}
  artificial_viscosity: 0.03
time:
  end_time: 1.0
  fps: 30
color: {space: velocity, scale: 1.0}
output:
  fields: [velocity, color]
