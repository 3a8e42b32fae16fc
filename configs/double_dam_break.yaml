# Two water columns at both ends of a closed tank collapse and collide in the middle.
extends: dam_break.yaml
name: double_dam_break
fluid_blocks:
  - min: [0.0, 0.0, 0.0]
    max: [0.05715, 0.1143, 0.0142875]
  - min: [0.34285, 0.0, 0.0]
    max: [0.4, 0.1143, 0.0142875]
time:
  end_time: 0.4
