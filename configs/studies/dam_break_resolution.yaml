# Martin & Moyce dam break at three particle spacings (a/10, a/15, a/20), two sound speeds:
# surge-front timing error (RMS over Z in [1.5, 3.5]) against wall time.
name: dam_break_resolution
scene: ../dam_break.yaml
metric: dam_break_front
reference: martin_moyce
set: {time.end_time: 0.2, time.fps: 100}
curves:
  tait_c20: {}
  tait_c40: {physics.eos.speed_of_sound: 40.0}
vary:
  particles.spacing: [0.005715, 0.00381, 0.0028575]
