# @package _global_
# experiment=reflex_control with the robot's motion among the features (issue 26, item 4): each light bump tile coded
# over [0, 1000] counts (the near range, as `warm_start` near's: the best cell so far), and the drive command in
# effect, the requested left and right wheel velocities (Open Interface packets 42 and 41, mm/s, over the schema's
# [-500, 500]), tile coded alone and each with every light bump.
# Why: the same readings mean another thing while the robot drives at a wall, backs off from it or turns beside it,
# and the question asks what driving forward from here gives.  Packets 41-42 are in every stream: the simulator's,
# the real logs' mapped CSVs, the live Open Interface stream (no privileged state).  Diagnostic before this file was
# declared (not a result; seeds 60 and 62, already read): the least-squares fit of forward-rollout returns on these
# features had NRMSE 0.61-0.66 -> 0.51-0.56 on two `reality` episodes against the near features alone.
# Measured on fresh held seeds: docs/control.md, "The robot's motion, and the advisers' wheels".
#   python -m transfer.app experiment=reflex_control_motion adviser=warm_start reflex=bump seed=0
defaults:
  - reflex_control
  - _self_

experiment:
  description: "reflex_control with the near light bumps and the drive command (requested wheel velocities)"
transfer:
  features:
    signals:
      - {name: light_bump_left_signal, low: 0, high: 1000, single: false}
      - {name: light_bump_front_left_signal, low: 0, high: 1000, single: false}
      - {name: light_bump_center_left_signal, low: 0, high: 1000, single: false}
      - {name: light_bump_center_right_signal, low: 0, high: 1000, single: false}
      - {name: light_bump_front_right_signal, low: 0, high: 1000, single: false}
      - {name: light_bump_right_signal, low: 0, high: 1000, single: false}
      - {name: bump, tiles: 1}
      - {name: requested_left_velocity}
      - {name: requested_right_velocity}
    pairs:
      - [light_bump_left_signal, bump]
      - [light_bump_front_left_signal, bump]
      - [light_bump_center_left_signal, bump]
      - [light_bump_center_right_signal, bump]
      - [light_bump_front_right_signal, bump]
      - [light_bump_right_signal, bump]
      - [light_bump_left_signal, light_bump_front_left_signal]
      - [light_bump_front_left_signal, light_bump_center_left_signal]
      - [light_bump_center_left_signal, light_bump_center_right_signal]
      - [light_bump_center_right_signal, light_bump_front_right_signal]
      - [light_bump_front_right_signal, light_bump_right_signal]
      - [light_bump_left_signal, requested_left_velocity]
      - [light_bump_left_signal, requested_right_velocity]
      - [light_bump_front_left_signal, requested_left_velocity]
      - [light_bump_front_left_signal, requested_right_velocity]
      - [light_bump_center_left_signal, requested_left_velocity]
      - [light_bump_center_left_signal, requested_right_velocity]
      - [light_bump_center_right_signal, requested_left_velocity]
      - [light_bump_center_right_signal, requested_right_velocity]
      - [light_bump_front_right_signal, requested_left_velocity]
      - [light_bump_front_right_signal, requested_right_velocity]
      - [light_bump_right_signal, requested_left_velocity]
      - [light_bump_right_signal, requested_right_velocity]
