# What `python -m sim.calibrate` fits for the light-bump setting (experiment=lightbump_transfer), and how it scores
# a simulation against the real logs (sim/calibrate/objectives/statistics.py documents the objective).
#
# params: dotted paths into the composed `sim` node -> [low, high] or [low, high, log] (searched on a log scale).
#   domain.*  domain settings (sim/config.py DomainConfig); a missing per-sensor entry is the default (gain 1,
#             offset 0, bearing 0);
#   arena.*   scene settings: written to the output domain's `scene:` (applied to the arena by sim.arena.layout).
# Every nominal value must lie inside its range (the search starts there).
params:
  # scene: the wall's distance from the robot's centre (nominal 0.19 m; R6_wall_2 was farther).  The wall's angle is
  # not fitted for a single wall: the robot spins in place, so the angle only sets the phase, which the objective
  # ignores (for the corner arena fit `arena.walls.1.bearing_deg`, the angle between the walls).
  arena.walls.0.distance: [0.18, 0.42]
  # wheel speeds: actual / commanded (the real Roombas spun at +53..64 / -58..71 mm/s when told +-50)
  domain.wheels.speed_gain_left: [0.8, 1.6]
  domain.wheels.speed_gain_right: [0.8, 1.6]
  # light-bump range curve: signal = offset + sensor_offset + gain * sensor_gain * reflectance * curve(d)
  domain.light_bump.gain: [1500.0, 12000.0, log]
  domain.light_bump.d0: [0.015, 0.12, log]
  domain.light_bump.exponent: [1.0, 4.0]
  domain.light_bump.reach: [0.15, 0.5]
  # per-sensor gain (the global offset is not fitted: the six per-sensor offsets carry it)
  domain.light_bump.sensor_gain.left: [0.4, 2.5, log]
  domain.light_bump.sensor_gain.front_left: [0.4, 2.5, log]
  domain.light_bump.sensor_gain.center_left: [0.4, 2.5, log]
  domain.light_bump.sensor_gain.center_right: [0.4, 2.5, log]
  domain.light_bump.sensor_gain.front_right: [0.4, 2.5, log]
  domain.light_bump.sensor_gain.right: [0.4, 2.5, log]
  # per-sensor offset, counts (added to domain.light_bump.offset = 4)
  domain.light_bump.sensor_offset.left: [-10.0, 40.0]
  domain.light_bump.sensor_offset.front_left: [-10.0, 40.0]
  domain.light_bump.sensor_offset.center_left: [-10.0, 40.0]
  domain.light_bump.sensor_offset.center_right: [-10.0, 40.0]
  domain.light_bump.sensor_offset.front_right: [-10.0, 40.0]
  domain.light_bump.sensor_offset.right: [-10.0, 40.0]
  # bearings: robot.light_bumps[i].yaw_deg (+-10, +-35, +-65 deg, an estimate) within +-8 deg
  domain.light_bump.bearing_offset_deg.left: [-8.0, 8.0]
  domain.light_bump.bearing_offset_deg.front_left: [-8.0, 8.0]
  domain.light_bump.bearing_offset_deg.center_left: [-8.0, 8.0]
  domain.light_bump.bearing_offset_deg.center_right: [-8.0, 8.0]
  domain.light_bump.bearing_offset_deg.front_right: [-8.0, 8.0]
  domain.light_bump.bearing_offset_deg.right: [-8.0, 8.0]
  # noise: additive (counts) and multiplicative
  domain.light_bump.noise_std: [0.0, 30.0]
  domain.light_bump.noise_rel: [0.0, 0.3]

objective:
  signals: [light_bump_left_signal, light_bump_front_left_signal, light_bump_center_left_signal,
            light_bump_center_right_signal, light_bump_front_right_signal, light_bump_right_signal]
  encoders: [left_encoder_counts, right_encoder_counts]
  start_s: 1.5          # skip the still second and the spin-up
  quantiles: 100        # Wasserstein-1 on 100 mid-point quantiles per signal
  grid_dt: 0.03         # s, resampling grid of the correlations
  period_lags: 1.25     # autocorrelation over 1.25 spin periods (the period from the real encoders)
  scale_floor: 20.0     # counts: per-signal normaliser max(std of the real signal, 20)
  weights: {quantile: 1.0, acf: 1.0, xcorr: 0.5, wheels: 4.0}

popsize: null           # CMA-ES population; null: 4 + 3 ln(d) (13 for the 27 parameters above)
sigma0: 0.25            # initial step size in the unit box
sim_seed: null          # simulator seed of every candidate (common random numbers); null: the calibration seed
max_s: null             # use only the first max_s seconds of each real log (quick runs, tests)
evaluate_on: []         # after fitting, also report nominal vs calibrated discrepancy on these logs
