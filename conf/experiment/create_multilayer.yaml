# @package _global_
# Sec. IV.A / Fig. 4 in simulation: a Create 1 spinning counter-clockwise over tape for 20 minutes (a new random speed
# every 2 minutes).  Primaries: the thresholded L, FL, FR cliff sensors (and R, the reference) at 4 and 30 steps from
# the sensor features.  Secondary: R at 4 and 30 steps from only the L/FL/FR primaries' outputs, tile coded
# individually and in pairs, with history.  Does the secondary beat the reference primary, as in the paper?
defaults:
  - /sim/robot@sim.robot: create1
  - /sim/arena@sim.arena: tape_floor
  - /sim/behaviour@sim.behaviour: spin_random_speed
  - /sim/domain@sim.domain: nominal
  - /sim/physics@sim.physics: default

experiment:
  name: create_multilayer
  family: create_multilayer
  description: "Fig. 4: primary GVFs of the L/FL/FR cliff sensors feed a secondary GVF of the Right one"
  headline: [secondary_right_4, primary_right_4, secondary_right_30, primary_right_30]
sim:
  seed: ${seed}
  duration_s: 1200.0     # the paper's 20 minutes: 80000 packets of 15 ms
  gui: false
  ground_truth: false
learner:
  form: cumulative
  trace: accumulating
  lam: 0.9
  alpha: 0.1
evaluation:
  window: 400
  checkpoints: [4000, 20000, 40000]
topology:
  name: create_multilayer
  layers:
    - name: primary
      features:
        # the paper's sensors: 4 thresholded cliff sensors, the wall sensor, the wheel speeds
        signals:
          - {name: cliff_left, low: 0, high: 1, tiles: 1}
          - {name: cliff_front_left, low: 0, high: 1, tiles: 1}
          - {name: cliff_front_right, low: 0, high: 1, tiles: 1}
          - {name: cliff_right, low: 0, high: 1, tiles: 1}
          - {name: wall_signal, low: 0, high: 1200, tiles: 8}
          - {name: requested_right_velocity, low: 0, high: 300, tiles: 6, single: false}
        pairs:
          - [cliff_left, requested_right_velocity]
          - [cliff_front_left, requested_right_velocity]
          - [cliff_front_right, requested_right_velocity]
          - [cliff_right, requested_right_velocity]
        tilings: 4
        history: 2
      groups:
        - {name: primary_left, target: cliff_left, timescales: [4, 30]}
        - {name: primary_front_left, target: cliff_front_left, timescales: [4, 30]}
        - {name: primary_front_right, target: cliff_front_right, timescales: [4, 30]}
        - {name: primary_right, target: cliff_right, timescales: [4, 30]}
    - name: secondary
      features:
        signals:
          - {name: primary_left_4}
          - {name: primary_left_30}
          - {name: primary_front_left_4}
          - {name: primary_front_left_30}
          - {name: primary_front_right_4}
          - {name: primary_front_right_30}
        all_pairs: true
        tilings: 4
        tiles: 6
        history: 2
      groups:
        - {name: secondary_right, target: cliff_right, timescales: [4, 30]}
plot:
  gvfs: [primary_right_4, secondary_right_4, primary_right_30, secondary_right_30]
  last_steps: 1500
