# What `python -m transfer.calibrate` fits for the light-bump setting (experiment=lightbump_transfer), how each log's scene
# is searched, and (the `objective` group, conf/calibrate/objective/) how a simulation is scored against the real logs.
#
# params: dotted paths into the composed `sim` node -> [low, high] or [low, high, log] (searched on a log scale).
#   domain.*  ROBOT settings (sim/config.py DomainConfig), one value for every calibration log, fitted by CMA-ES; a
#             missing per-sensor entry is the default (gain 1, offset 0, bearing 0); every nominal value must lie
#             inside its range (the search starts there);
#   arena.*   SCENE settings, fitted PER LOG for every robot candidate (transfer/sim2real/calibration/scene.py: a grid over the range,
#             then refinement); written to the output domain's `scene_fit:` (informational), not to `scene:`.
defaults:
  - objective: statistics   # objective=prediction (or calibrate/objective=prediction) for the adviser's zero-shot NRMSE
  - engine: local           # engine=submitit (or calibrate/engine=submitit): the candidates as submitit jobs
  - _self_

params:
  # scene, per log: the wall's distance from the robot's centre to its face (nominal 0.19 m; R6_wall_2 was farther),
  # from just outside the robot's radius (0.174 m: a nearer wall would overlap the body, and the physics pushes the
  # robot off it) to where the light bumps hardly see it.  The wall's angle is not fitted for a single wall: the robot
  # spins in place, so the angle only sets the phase, which neither objective depends on (for the corner arena fit
  # `arena.walls.1.bearing_deg`, the angle between the walls).
  arena.walls.0.distance: [0.175, 0.375]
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

scene_search:           # each log's scene, per robot candidate (transfer/sim2real/calibration/scene.py)
  grid: 5               # points per scene parameter over its range (0.175, 0.225, ..., 0.375 m)
  refine: 2             # levels of refinement around each log's best point: resolution (range / (grid - 1)) / 2^refine

popsize: null           # CMA-ES population; null: 4 + 3 ln(d) (13 for the 26 robot parameters above)
converge: null          # calibrate.converge={tol:0.002,patience:5}: stop once the best score improved by <= tol (relative) over the
                        # last `patience` generations (budget: the most it may spend); null: the budget alone
sigma0: 0.25            # initial step size in the unit box
sim_seed: null          # simulator seed of every candidate (common random numbers); null: the calibration seed
max_s: null             # use only the first max_s seconds of each real log (quick runs, tests)
evaluate_on: []         # after fitting, also report nominal vs calibrated objective on these logs (scene profiled)
