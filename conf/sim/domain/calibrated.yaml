# Calibrated simulator domain `calibrated`: written by `python -m transfer.calibrate` (transfer/sim2real/calibration.py) at 2026-12-16T04:05:25+00:00.
# git commit c67a6bc055d9bde2cb1101e8cef774a372a66d17
# command: python -m transfer.calibrate experiment=lightbump_transfer real.path=runs/data/clemson-roomba/LightBump_R3_wall_1.txt,runs/data/clemson-roomba/LightBump_R6_wall_1.txt budget=120 seed=0 n_jobs=2 out=conf/sim/domain/calibrated.yaml plot=benchmarks/results/calibration_overlay.png calibrate.evaluate_on=[runs/data/clemson-roomba/LightBump_R3_wall_1.txt,runs/data/clemson-roomba/LightBump_R3_corner_1.txt,runs/data/clemson-roomba/LightBump_R6_wall_1.txt,runs/data/clemson-roomba/LightBump_R6_wall_2.txt,runs/data/clemson-roomba/LightBump_R6_corner_1.txt] progress=false
# real logs it was fitted to (sha256):
#   LightBump_R6_wall_1.txt  811ae5009aab898cbb771b3f1c646f221b6aaad25ffb5df422cb5f69a7b050ab
#   LightBump_R3_wall_1.txt  c99e6943e231d62b239ce4bb5115243a5d5ee428d396431442176578de823a11
# budget 120 simulations (10 CMA-ES generations of 13), seed 0, simulator seed 0, 27 parameters
# discrepancy: initial (nominal) 1.3326 -> final 0.7058
#   LightBump_R6_wall_1.txt: 1.6745 -> 0.9179
#   LightBump_R3_wall_1.txt: 0.9907 -> 0.4938
# fitted (nominal -> calibrated, [range]):
#   arena.walls.0.distance: 0.19 -> 0.206698 [0.18, 0.42]
#   domain.wheels.speed_gain_left: 1 -> 1.15136 [0.8, 1.6]
#   domain.wheels.speed_gain_right: 1 -> 1.21634 [0.8, 1.6]
#   domain.light_bump.gain: 4300 -> 8223.25 [1500, 12000, log]
#   domain.light_bump.d0: 0.04 -> 0.0325445 [0.015, 0.12, log]
#   domain.light_bump.exponent: 2 -> 2.82503 [1, 4]
#   domain.light_bump.reach: 0.3 -> 0.392755 [0.15, 0.5]
#   domain.light_bump.sensor_gain.left: 1 -> 1.22935 [0.4, 2.5, log]
#   domain.light_bump.sensor_gain.front_left: 1 -> 1.87448 [0.4, 2.5, log]
#   domain.light_bump.sensor_gain.center_left: 1 -> 1.6077 [0.4, 2.5, log]
#   domain.light_bump.sensor_gain.center_right: 1 -> 0.967366 [0.4, 2.5, log]
#   domain.light_bump.sensor_gain.front_right: 1 -> 1.17675 [0.4, 2.5, log]
#   domain.light_bump.sensor_gain.right: 1 -> 1.03276 [0.4, 2.5, log]
#   domain.light_bump.sensor_offset.left: 0 -> 3.50967 [-10, 40]
#   domain.light_bump.sensor_offset.front_left: 0 -> 7.04805 [-10, 40]
#   domain.light_bump.sensor_offset.center_left: 0 -> 11.6274 [-10, 40]
#   domain.light_bump.sensor_offset.center_right: 0 -> 17.442 [-10, 40]
#   domain.light_bump.sensor_offset.front_right: 0 -> 13.2634 [-10, 40]
#   domain.light_bump.sensor_offset.right: 0 -> 18.3307 [-10, 40]
#   domain.light_bump.bearing_offset_deg.left: 0 -> 4.81784 [-8, 8]
#   domain.light_bump.bearing_offset_deg.front_left: 0 -> -1.1723 [-8, 8]
#   domain.light_bump.bearing_offset_deg.center_left: 0 -> 0.835061 [-8, 8]
#   domain.light_bump.bearing_offset_deg.center_right: 0 -> -1.80248 [-8, 8]
#   domain.light_bump.bearing_offset_deg.front_right: 0 -> -5.40688 [-8, 8]
#   domain.light_bump.bearing_offset_deg.right: 0 -> -2.51982 [-8, 8]
#   domain.light_bump.noise_std: 0 -> 5.9432 [0, 30]
#   domain.light_bump.noise_rel: 0 -> 0.00425878 [0, 0.3]
# Edited by hand (h/calib2) into a robot domain: the `scene: {}` this calibration
# wrote (one wall fitted jointly to both logs, CAL_VERSION 1) is removed, so that the wall is the arena's or the session
# variation's (lightbump_transfer varies it; a domain's scene and the variation may not name one setting).  The robot
# parameters below are unchanged.  `python -m transfer.calibrate` now fits the robot jointly and
# the wall per log, writing a robot domain (default out=conf/sim/domain/calibrated_robot.yaml).
name: calibrated
reflectance: {beige_tile: 0.8, black_tile: 0.14, black_tape: 0.05, blue_tape: 0.45, white_wall: 0.85, cardboard: 0.6, white_plastic: 0.8,
  dark_plastic: 0.25}
cliff:
  gain: 1450.0
  offset: 20.0
  noise_std: 0.0
  noise_rel: 0.0
  d0: 0.03
  exponent: 2.0
  reach: 0.06
  ref_distance: 0.025
  threshold: 400.0
  latency_packets: 0
  sensor_gain: {}
wall:
  gain: 1200.0
  offset: 0.0
  noise_std: 0.0
  noise_rel: 0.0
  d0: 0.04
  exponent: 2.0
  reach: 0.2
  ref_distance: 0.0
  threshold: 100.0
  latency_packets: 0
  sensor_gain: {}
light_bump:
  gain: 8223.249076083659
  offset: 4.0
  noise_std: 5.943202561239526
  noise_rel: 0.004258777134768454
  d0: 0.03254453416465622
  exponent: 2.8250308098500057
  reach: 0.3927546269122375
  ref_distance: 0.0
  threshold: 125.0
  latency_packets: 0
  sensor_gain: {left: 1.2293542263282273, front_left: 1.8744830988579089, center_left: 1.6076953114347698, center_right: 0.9673658456014224,
    front_right: 1.176750179780901, right: 1.032760174205113}
  sensor_offset: {left: 3.5096748484357647, front_left: 7.04805201594278, center_left: 11.627374543033117, center_right: 17.44200998786856,
    front_right: 13.26339420327285, right: 18.330670183743333}
  bearing_offset_deg: {left: 4.817844998250147, front_left: -1.1722952902521353, center_left: 0.8350613507552964, center_right: -1.8024812008575353,
    front_right: -5.40687558724842, right: -2.5198208962930755}
wheels: {friction: 1.0, speed_gain_left: 1.1513581156475807, speed_gain_right: 1.2163393743938546, slip_left: 0.0, slip_right: 0.0,
  velocity_lag_s: 0.0}
stream: {jitter_std_s: 0.0, drop_prob: 0.0}
layout_seed: null
strip_jitter: {xy_std: 0.0, angle_std_deg: 0.0}
randomize: {}
scene: {}
