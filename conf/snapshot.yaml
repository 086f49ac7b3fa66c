# Primary config of `python -m sim.snapshot`: a PNG from above of the arena, the robot and its sensor footprints.
#   python -m sim.snapshot robot=create2 arena=corner out=arena.png
defaults:
  - sim/robot: create1
  - sim/arena: tape_floor
  - sim/behaviour: spin_random_speed
  - sim/domain: nominal
  - sim/physics: default
  - _self_

seed: 0
out: runs/sim/${sim.robot.name}_${sim.arena.name}.png
width: 1000               # pixels (square)
view_size: 1.4            # metres of floor across the image, centred on the robot's start
after_s: 0.0              # simulate this long first (the robot moves), then take the picture

sim:
  seed: ${seed}
  duration_s: null
  gui: false
  ground_truth: false

hydra:
  run:
    dir: runs/sim/hydra/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
