# calibrate/objective=statistics (the default): signal statistics of the light-bump spin, real vs simulated
# (transfer/sim2real/calibration/objectives/statistics.py documents it).  Override e.g. calibrate.objective.weights.acf=0.5.
name: statistics
signals: [light_bump_left_signal, light_bump_front_left_signal, light_bump_center_left_signal,
          light_bump_center_right_signal, light_bump_front_right_signal, light_bump_right_signal]
encoders: [left_encoder_counts, right_encoder_counts]
start_s: 1.5          # skip the still second and the spin-up
quantiles: 100        # Wasserstein-1 on 100 mid-point quantiles per signal
grid_dt: 0.03         # s, resampling grid of the correlations
period_lags: 1.25     # autocorrelation over 1.25 spin periods (the period from the real encoders)
scale_floor: 20.0     # counts: per-signal normaliser max(std of the real signal, 20)
weights: {quantile: 1.0, acf: 1.0, xcorr: 0.5, wheels: 4.0}
