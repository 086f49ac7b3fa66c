# @package _global_
# experiment=reflex_control with the light bumps' log rates among the features (issue 26, item 4): besides each
# light bump's reading x (tile coded over [0, 1000] counts, the near range), its log rate over 5 packets (75 ms),
# r_t = ln((x_t + 20) / (x_{t-5} + 20)) (transfer.sim2real.questions.log_rate), tile coded alone and with x.
# Why: x ~ g rho (d0 / (d + d0))^2.2 confounds the distance with the sensor's gain g (unknown between simulation and
# robot) and the surface's reflectance rho (a dark box reads 1/4 of a white wall), so one reading can be 3 cm or 10 cm
# away; its log rate cancels g and rho, and driving at v is ~ 2.2 v (5 dt) / (d + d0), how soon the contact comes
# (the optical tau of looming, Lee 1976).  k = 5 and the floor c = 20 counts were fixed from the sensor model and the
# real logs' idle noise before any episode with these features ran; the range [-1, 1] is log_rate's default.
#   python -m transfer.app experiment=reflex_control_looming adviser=warm_start reflex=bump seed=0
defaults:
  - reflex_control
  - _self_

experiment:
  description: "reflex_control with the light bumps' log rates (looming) among the features"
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
      - {name: light_bump_left_signal_dlog5}
      - {name: light_bump_front_left_signal_dlog5}
      - {name: light_bump_center_left_signal_dlog5}
      - {name: light_bump_center_right_signal_dlog5}
      - {name: light_bump_front_right_signal_dlog5}
      - {name: light_bump_right_signal_dlog5}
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
      - [light_bump_left_signal, light_bump_left_signal_dlog5]
      - [light_bump_front_left_signal, light_bump_front_left_signal_dlog5]
      - [light_bump_center_left_signal, light_bump_center_left_signal_dlog5]
      - [light_bump_center_right_signal, light_bump_center_right_signal_dlog5]
      - [light_bump_front_right_signal, light_bump_front_right_signal_dlog5]
      - [light_bump_right_signal, light_bump_right_signal_dlog5]
