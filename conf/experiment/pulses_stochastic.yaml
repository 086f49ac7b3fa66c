# @package _global_
# Stochastic square pulses (random pulse lengths and gaps, seeded by `seed`), shifted copies as S1, S2, S3.
defaults:
  - override /topology: pulses_history

experiment:
  name: pulses_stochastic
  family: pulses
  headline: [strong_s3_4, weak_s3_4, primary_s1_4]
  description: "stochastic square pulses, two-layer topology (Fig. 2)"
pulses:
  stochastic: true
plot:
  gvfs: [primary_s1_4, strong_s3_4, weak_s3_4]
