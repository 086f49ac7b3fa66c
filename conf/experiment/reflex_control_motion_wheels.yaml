# @package _global_
# experiment=reflex_control_motion with the advisers' simulator wheels calibrated (issue 26, item 4): the nominal
# domain (sim.domain) with the wheel speed gains that `python -m transfer.calibrate` fitted to two real Roomba logs
# (conf/sim/domain/calibrated.yaml, 2026-12-16, commit c67a6bc: left 1.151, right 1.216; the five real logs' encoders
# give 1.05-1.23 and 1.16-1.39), every other setting nominal.  Only the wheels: the calibrated light-bump model made
# the prediction experiments' advice worse, and the robot's speed sets how soon a bump comes.  The copy is checked
# against calibrated.yaml by tests/control/test_control_motion.py.  The robot (control.domain) is unchanged.
# Measured on fresh held seeds: docs/control.md, "The robot's motion, and the advisers' wheels".
#   python -m transfer.app experiment=reflex_control_motion_wheels adviser=warm_start reflex=bump seed=0
defaults:
  - reflex_control_motion
  - _self_

experiment:
  description: "reflex_control_motion, the advisers' simulator with the calibrated wheel speed gains"
sim:
  domain:
    name: nominal_calibrated_wheels
    wheels:
      speed_gain_left: 1.1513581156475807
      speed_gain_right: 1.2163393743938546
