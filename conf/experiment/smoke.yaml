# @package _global_
# The whole transfer pipeline in one invocation, small (under a minute): a 2-minute simulation, an adviser, the
# `none` and `frozen` arms on the first 2 minutes of the shipped log, and the report.  The test suite runs it.
defaults:
  - create_transfer
  - _self_

experiment:
  name: smoke
  family: smoke
  description: "the transfer pipeline end to end, small"
evaluation:
  window: 200
transfer:
  sim_duration_s: 120.0
  real_max_s: 120.0
  arms: [none, frozen]
adviser:
  register: false
plot:
  last_steps: 600
