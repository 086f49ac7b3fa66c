# @package _global_
# Sec. IV.B / Fig. 5: three deterministic square pulses; weak primaries boosted into a strong S3 predictor.
defaults:
  - override /topology: pulses_boosting

experiment:
  name: pulses_boosting
  family: pulses
  headline: [strong_s3_4, weak_s3_4, primary_s1_4]
  description: "weak predictors (phi = [1, S, 1-S]) of S1, S2 combined into a strong predictor of S3 (Fig. 5)"
pulses:
  stochastic: false
plot:
  gvfs: [primary_s1_4, strong_s3_4, weak_s3_4]
