# Primary config of `python -m sim.serve` (a virtual Create on a pty; sim/serve.py).
#   python -m sim.serve robot=create2 arena=wall [seed=0] [realtime=false] [duration_s=60]
# `robot=`, `arena=`, `domain=`, `physics=` are short for the groups sim/robot=, ... (as in sim.record).
defaults:
  - sim/robot: create2
  - sim/arena: wall
  - sim/behaviour: spin_constant   # not used: the client drives the robot (Drive / Drive Direct)
  - sim/domain: nominal
  - sim/physics: default
  - _self_

seed: 0
realtime: true            # packets paced to the wall clock (15 ms each); false: as fast as the reader takes frames
duration_s: null          # stop after this many wall seconds (default: until SIGINT/SIGTERM)
stats: null               # write the final counts (frames sent, commands, ...) as JSON here
command_log: null         # write every command received as a JSON line here (opcode, name, data, packet index)
faults:                   # misbehave on purpose, to test a controller (counted in stream frames sent)
  silent_after_frames: null   # then send nothing more
  garbage_after_frames: null  # then, for garbage_frames frames, alternately a broken checksum / random bytes first
  garbage_frames: 0
  garbage_bytes: 7
  hangup_after_frames: null   # then close the port and exit
  bump_after_frames: null     # then, for bump_frames frames, the left bumper pressed (packet 7 bit 1)
  bump_frames: 1

sim:
  seed: ${seed}
  duration_s: null
  gui: false
  ground_truth: false

hydra:
  run:
    dir: runs/sim/serve/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  job:
    chdir: false
