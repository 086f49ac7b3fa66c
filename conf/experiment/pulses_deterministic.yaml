# @package _global_
# Deterministic square pulses; primaries with a history of their signal, a secondary layer on their outputs.
defaults:
  - override /topology: pulses_history

experiment:
  name: pulses_deterministic
  family: pulses
  headline: [strong_s3_4, weak_s3_4, primary_s1_4]
  description: "deterministic square pulses, two-layer topology (Fig. 2)"
pulses:
  stochastic: false
plot:
  gvfs: [primary_s1_4, strong_s3_4, weak_s3_4]
