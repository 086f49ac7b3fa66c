# Primary config of `python -m sim.record` (typed by sim/config.py: unknown keys and wrong types fail at start-up).
#   python -m sim.record robot=create1 arena=tape_floor behaviour=spin_random_speed duration_s=1200 seed=0 out=PATH
# `robot=`, `arena=`, `behaviour=`, `domain=`, `physics=` are short for the groups sim/robot=, sim/arena=, ...
defaults:
  - sim/robot: create1
  - sim/arena: tape_floor
  - sim/behaviour: spin_random_speed
  - sim/domain: nominal
  - sim/physics: default
  - _self_

seed: 0
duration_s: null          # default: the behaviour's duration
gui: false                # true: watch it in a PyBullet window (needs a display), in real time
out: runs/sim/${sim.robot.name}_${sim.arena.name}_${sim.behaviour.name}_${sim.domain.name}_seed${seed}.parquet
notes: ""
progress: true

sim:
  seed: ${seed}
  duration_s: ${duration_s}
  gui: ${gui}
  ground_truth: false     # true: add the robot's true pose (sim_x, sim_y, sim_yaw) as extra columns

hydra:
  run:
    dir: runs/sim/hydra/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/sim/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
