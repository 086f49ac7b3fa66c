# The model's view of the world: the nominal sim-real profile.  Everything in which a real robot may differ from
# the model lives in this group (reflectances, sensor responses, wheels, stream); `reality` is a different one.
#
# IR response of every sensor: signal = offset + gain * sensor_gain * reflectance * curve(d) / curve(ref_distance)
# (+ noise), quantised to 0..4095; curve(d) = 1 / (1 + (d / d0)^exponent), shifted to reach 0 at `reach`.
name: nominal
reflectance:          # IR reflectance 0..1 (estimates)
  beige_tile: 0.80
  black_tile: 0.14
  black_tape: 0.05
  blue_tape: 0.45
  white_wall: 0.85
  cardboard: 0.60
  white_plastic: 0.80
  dark_plastic: 0.25
cliff:                # Create 1 cliff signals: dark floor ~30-240, light ~680-1440 (create-robot-facts.md)
  gain: 1450.0        # beige (0.80) at the mounting height -> ~1180
  offset: 20.0
  noise_std: 0.0
  noise_rel: 0.0
  d0: 0.03
  exponent: 2.0
  reach: 0.06
  ref_distance: 0.025 # the sensors' height above the floor
  threshold: 400.0    # cliff bit when the signal falls below: black tile and tape read as "cliff"
  latency_packets: 0
  sensor_gain: {}
wall:
  gain: 1200.0
  offset: 0.0
  noise_std: 0.0
  noise_rel: 0.0
  d0: 0.04
  exponent: 2.0
  reach: 0.20
  ref_distance: 0.0
  threshold: 100.0    # (the wall bit is not in the log table)
  latency_packets: 0
  sensor_gain: {}
light_bump:           # real Roomba near a wall peaks ~2800-3700, idles ~0-20 (shared/real/clemson-roomba-lightbump)
  gain: 4300.0
  offset: 4.0
  noise_std: 0.0
  noise_rel: 0.0
  d0: 0.04
  exponent: 2.0
  reach: 0.30
  ref_distance: 0.0
  threshold: 125.0    # the real logs switch their light-bumper bits at ~125 counts
  latency_packets: 0
  sensor_gain: {}
wheels:
  friction: 1.0
  speed_gain_left: 1.0
  speed_gain_right: 1.0
  slip_left: 0.0
  slip_right: 0.0
  velocity_lag_s: 0.0
stream:
  jitter_std_s: 0.0
  drop_prob: 0.0
layout_seed: null     # use the arena's
strip_jitter: {xy_std: 0.0, angle_std_deg: 0.0}
randomize: {}
