# @package _global_
# The real-data setting: a Create 2 spinning near a wall (the protocol of the real Roomba logs of
# ../shared/real/clemson-roomba-lightbump); each light-bump signal, normalised to [0, 1], 8 and 32 steps ahead
# (instantaneous form).  Real data: one of those logs per run, through the clemson_lightbump mapping:
#   python -m transfer.app experiment=lightbump_transfer adviser=frozen real.path=.../LightBump_R3_wall_1.txt
defaults:
  - /sim/robot@sim.robot: create2
  - /sim/arena@sim.arena: wall
  - /sim/behaviour@sim.behaviour: spin_constant
  - /sim/domain@sim.domain: nominal
  - /sim/physics@sim.physics: default
  - /sim/domain@ensemble_domain: randomized
  - /real: clemson_lightbump

experiment:
  name: lightbump_transfer
  family: transfer
  description: "sim-trained light-bump advisers on real Roomba logs"
  headline: [light_bump_left_8, light_bump_front_left_8, light_bump_center_left_8]
learner:
  form: instantaneous
  lam: 0.9
  alpha: 0.1
adviser:
  learner:              # the advisers' own learner in simulation (sweeping learner.* leaves the advisers as they are)
    form: instantaneous
    lam: 0.9
    alpha: 0.1
  bank:                 # adviser=bank | safe: the scene hypotheses, one adviser each (wall or corner x distance)
    scenes:
      arena.walls.*.distance: [0.15, 0.17, 0.19, 0.21, 0.23, 0.25, 0.27, 0.29, 0.31]
    arenas: [wall, corner]
    also:               # more hypotheses, one each: other behaviours and arenas than the spin by a wall
      - {arena: box_room, behaviour: spin_constant}   # nothing in range (the room's walls are 1.25 m away)
      - {arena: box_room, behaviour: wander}          # driving into walls and boxes and backing off
      - {behaviour: wander}                           # driving at the wall and backing off
    grow:               # adviser.bank.grow.enabled=true: a bank that grows while the log plays (issue 25, Deliver 3;
      enabled: false    # transfer/sim2real/growth.py). Declared 2026-12-25 07:56, before any run of it:
      window_s: 12.0    # the trigger's window: about one spin turn of the real logs (11-12 s at 53-71 mm/s)
      min_s: 12.0       # not before one turn has been seen
      explained: 0.0    # trigger: over the last turn the bank is no better than predicting 0 (where learning from
                        # scratch starts): it explains none of its targets' energy (transfer/sim2real/growth.py)
      fit_min_s: 12.0   # the scene is fitted to at least one turn of the stream
      scenes:           # the candidates: the simulator's wall and corner scenes over a wider range than the bank's,
        arena.walls.*.distance: [0.13, 0.19, 0.25, 0.31, 0.37, 0.43, 0.49]   # spun at a constant or a random speed,
      arenas: [wall, corner]                                                   # and the box room in every behaviour
      behaviours: [spin_constant, spin_random_speed]
      also:
        - {arena: box_room, behaviour: spin_constant}
        - {arena: box_room, behaviour: spin_random_speed}
        - {arena: box_room, behaviour: wander}
        - {behaviour: wander}
      session_s: 60.0   # the new adviser's simulated session (the bank's: transfer.sim_duration_s = 180 s)
      max_new: 1
      latency_s: null   # it joins after the fit's and the training's wall time on this machine (measured)
evaluation:
  window: 100
transfer:
  setting: lightbump_transfer
  sim_duration_s: 180.0
  sim_sessions: 1
  session_variation:    # what the seed varies in the advisers' simulated session: start heading, wall distance
    - {path: arena.robot_start.yaw_deg, low: 0.0, high: 360.0}
    - {path: arena.walls.0.distance, low: 0.16, high: 0.24}
  questions:
    - {name: light_bump_left, target: light_bump_left_signal, timescales: [8, 32], scale: 4095}
    - {name: light_bump_front_left, target: light_bump_front_left_signal, timescales: [8, 32], scale: 4095}
    - {name: light_bump_center_left, target: light_bump_center_left_signal, timescales: [8, 32], scale: 4095}
    - {name: light_bump_center_right, target: light_bump_center_right_signal, timescales: [8, 32], scale: 4095}
    - {name: light_bump_front_right, target: light_bump_front_right_signal, timescales: [8, 32], scale: 4095}
    - {name: light_bump_right, target: light_bump_right_signal, timescales: [8, 32], scale: 4095}
  features:
    signals:
      - {name: light_bump_left_signal}
      - {name: light_bump_front_left_signal}
      - {name: light_bump_center_left_signal}
      - {name: light_bump_center_right_signal}
      - {name: light_bump_front_right_signal}
      - {name: light_bump_right_signal}
    pairs:
      - [light_bump_left_signal, light_bump_front_left_signal]
      - [light_bump_front_left_signal, light_bump_center_left_signal]
      - [light_bump_center_left_signal, light_bump_center_right_signal]
      - [light_bump_center_right_signal, light_bump_front_right_signal]
      - [light_bump_front_right_signal, light_bump_right_signal]
    tilings: 4
    tiles: 8
    history: 0
plot:
  gvfs: [light_bump_left_8, light_bump_center_right_8, light_bump_right_32]
  last_steps: 3000        # the whole 46 s log
