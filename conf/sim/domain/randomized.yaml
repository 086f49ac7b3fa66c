# The nominal profile with domain randomisation: each session (seed) draws these settings uniformly from their
# [low, high].  Paths are fields of the domain config.
defaults:
  - nominal
  - _self_
name: randomized
randomize:
  reflectance.beige_tile: [0.65, 0.90]
  reflectance.black_tile: [0.08, 0.25]
  reflectance.black_tape: [0.03, 0.10]
  reflectance.blue_tape: [0.30, 0.55]
  cliff.gain: [1300.0, 1650.0]
  cliff.offset: [10.0, 40.0]
  cliff.noise_std: [0.0, 15.0]
  cliff.threshold: [350.0, 450.0]
  light_bump.gain: [3500.0, 4800.0]
  wall.gain: [900.0, 1400.0]
  wheels.speed_gain_left: [0.95, 1.25]
  wheels.speed_gain_right: [0.95, 1.25]
  wheels.slip_left: [0.0, 0.06]
  wheels.slip_right: [0.0, 0.06]
  wheels.velocity_lag_s: [0.0, 0.15]
  stream.jitter_std_s: [0.0, 0.002]
  stream.drop_prob: [0.0, 0.02]
