# calibrate/engine=local (the default): each CMA-ES generation's robot candidates run on this machine's cores, in
# joblib's loky workers (n_jobs).  transfer/sim2real/calibration/engine.py says why the other engine is submitit.
name: local
