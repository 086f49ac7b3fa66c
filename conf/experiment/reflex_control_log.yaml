# @package _global_
# experiment=reflex_control with each light bump tile coded in ln(x + 20) instead of x (issue 26, item 4): the same
# signals, pairs, tilings and tiles (8 over the schema's 0-4095 counts, in ln: [ln 20, ln 4115]), one transform
# changed (transfer.sim2real.questions.log_reading).
# Why: a light bump reads x ~ g rho (d0 / (d + d0))^2.2 at distance d, so tiles of equal width in ln x are equal steps
# of ln(d + d0): fine close to an obstacle, where the reflex decides, coarse far from it; a gain g (unknown between
# simulation and robot) or a darker surface shifts ln x by a constant.  Over [0, 3000] (the standard features) a
# tile is 375 counts wide; over [0, 1000] (the near features) 125, and every reading above 1000 -- the last ~3 cm
# before a white wall, where most of the near features' missed collisions were seen by a side sensor -- falls in
# one tile.  The floor c = 20 counts (the real logs' idle noise) was fixed before any episode with these features.
#   python -m transfer.app experiment=reflex_control_log adviser=warm_start reflex=bump seed=0
defaults:
  - reflex_control
  - _self_

experiment:
  description: "reflex_control with the light bumps tile coded in ln(x + 20)"
transfer:
  features:
    signals:
      - {name: light_bump_left_signal_log, single: false}
      - {name: light_bump_front_left_signal_log, single: false}
      - {name: light_bump_center_left_signal_log, single: false}
      - {name: light_bump_center_right_signal_log, single: false}
      - {name: light_bump_front_right_signal_log, single: false}
      - {name: light_bump_right_signal_log, single: false}
      - {name: bump, tiles: 1}
    pairs:
      - [light_bump_left_signal_log, bump]
      - [light_bump_front_left_signal_log, bump]
      - [light_bump_center_left_signal_log, bump]
      - [light_bump_center_right_signal_log, bump]
      - [light_bump_front_right_signal_log, bump]
      - [light_bump_right_signal_log, bump]
      - [light_bump_left_signal_log, light_bump_front_left_signal_log]
      - [light_bump_front_left_signal_log, light_bump_center_left_signal_log]
      - [light_bump_center_left_signal_log, light_bump_center_right_signal_log]
      - [light_bump_center_right_signal_log, light_bump_front_right_signal_log]
      - [light_bump_front_right_signal_log, light_bump_right_signal_log]
