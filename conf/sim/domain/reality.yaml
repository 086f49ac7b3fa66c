# A deliberately different world, standing in for a real robot (the surrogate "real" logs in real_logs/ are
# recorded with it): another tape layout, tape laid a little off the plan, other reflectances and sensor gains,
# noise and latency, wheels that run fast and slip, a jittery host clock and lost packets.
# Where a number comes from the real Roomba logs (shared/real/clemson-roomba-lightbump) it says so.
name: reality
reflectance:
  beige_tile: 0.72
  black_tile: 0.20
  black_tape: 0.08
  blue_tape: 0.38
  white_wall: 0.78
  cardboard: 0.52
  white_plastic: 0.88
  dark_plastic: 0.18
cliff:
  gain: 1550.0
  offset: 35.0
  noise_std: 12.0
  noise_rel: 0.03
  d0: 0.028
  exponent: 2.2
  reach: 0.06
  ref_distance: 0.025
  threshold: 420.0
  latency_packets: 1
  sensor_gain: {left: 0.92, front_left: 1.06, front_right: 0.97, right: 1.10}
wall:
  gain: 1000.0
  offset: 3.0
  noise_std: 4.0
  noise_rel: 0.04
  d0: 0.035
  exponent: 2.2
  reach: 0.18
  ref_distance: 0.0
  threshold: 100.0
  latency_packets: 1
  sensor_gain: {}
light_bump:
  gain: 4000.0
  offset: 6.0
  noise_std: 2.0      # the real logs idle at ~0-20 counts
  noise_rel: 0.05
  d0: 0.035
  exponent: 2.2
  reach: 0.28
  ref_distance: 0.0
  threshold: 125.0
  latency_packets: 1
  # the real right light bump switches at ~286, the others at ~125: a different part, modelled as a weaker one
  sensor_gain: {left: 0.9, front_left: 1.1, center_left: 0.85, center_right: 0.95, front_right: 1.05, right: 0.6}
wheels:
  friction: 0.8
  speed_gain_left: 1.12  # the real Roombas ran 8-40 % faster than the commanded 50 mm/s (encoders vs command)
  speed_gain_right: 1.25
  slip_left: 0.03
  slip_right: 0.05
  velocity_lag_s: 0.12
stream:
  jitter_std_s: 0.0015   # host receive time (the real logs: median step 15.6 ms, spread of ~1 ms)
  drop_prob: 0.01
layout_seed: 7
strip_jitter: {xy_std: 0.01, angle_std_deg: 2.0}
randomize: {}
