# Primary config of `python -m sim.calibrate` (sim/calibrate/): fit simulator parameters to real robot logs.
#   python -m sim.calibrate experiment=lightbump_transfer real.path=A.txt,B.txt budget=200 seed=0 \
#       out=conf/sim/domain/calibrated.yaml
# The simulator (`sim`) and the real-log mapping (`real`) come from the experiment; what is fitted and the
# objective from the `calibrate` group (conf/calibrate/lightbump.yaml).
defaults:
  - experiment: lightbump_transfer
  - calibrate: lightbump
  - tracking: sqlite
  - _self_

seed: 0                   # CMA-ES seed (and the simulator seed of every candidate unless calibrate.sim_seed)
budget: 200               # simulations in all, the nominal one included
out: conf/sim/domain/calibrated.yaml   # the domain file; its stem is the domain's name (sim/domain=<stem>)
plot: runs/calibrate/calibration_overlay.png   # before/after overlay (also an MLflow artifact); null: none
n_jobs: -1                # parallel simulations (joblib/loky); -1: all cores
progress: true
paths:                    # as transfer.app's (the tracking configs interpolate them)
  root: runs
  cache: ${paths.root}/cache
  artifacts: ${paths.root}/mlartifacts

hydra:
  run:
    dir: runs/calibrate/hydra/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
  help:
    app_name: sim.calibrate
    header: |
      sim.calibrate: fit named simulator parameters (domain and scene, with ranges in calibrate.params) to real
      robot logs by CMA-ES; every evaluation is a full simulation of the logs' duration.  Writes a domain file
      usable as sim/domain=<name>, with its provenance in comments; each calibration is an MLflow run
      (tag stage=calibrate) with the discrepancy per evaluation, the fitted parameters and a before/after overlay.
    footer: |
      Settings (key=value):
        real.path=A.txt,B.txt      the real logs to fit (a list: real.path=[A.txt,B.txt] works too); their layout
                                   is the experiment's `real` mapping (real=clemson_lightbump, real.format=...)
        budget=200                 simulations in all (the nominal one included)
        seed=0                     CMA-ES seed: the same seed gives the same result, for any n_jobs
        out=conf/sim/domain/calibrated.yaml   the domain file written (name = file stem)
        plot=PATH.png              the before/after overlay figure (plot=null: none)
        n_jobs=-1                  parallel simulations (-1: all cores)
        calibrate=lightbump        what is fitted, and the objective (conf/calibrate/*.yaml; write your own file
                                   for another set); +calibrate.params.<path>=[low,high] adds or changes a range
        calibrate.max_s=10         use the first 10 s of each log only
        calibrate.popsize=, calibrate.sigma0=, calibrate.sim_seed=   CMA-ES population, step size, sim seed
        calibrate.objective.weights.{quantile,acf,xcorr,wheels}=W    terms of the discrepancy
        calibrate.evaluate_on=[C.txt,D.txt]   after fitting, report nominal vs calibrated on these logs too
        tracking=sqlite|server|none, tracking.uri=sqlite:////tmp/x.db   MLflow store
        sim/arena=corner, sim/robot=..., sim.duration_s is set from the logs
      Example:
        python -m sim.calibrate experiment=lightbump_transfer real.path=../shared/real/clemson-roomba-lightbump/LightBump_R3_wall_1.txt,../shared/real/clemson-roomba-lightbump/LightBump_R6_wall_1.txt budget=100 seed=0 out=conf/sim/domain/calibrated.yaml
        python -m transfer.app experiment=lightbump_transfer sim/domain=calibrated adviser=frozen real.path=...
    template: |
      ${hydra.help.header}
      Config groups (choose with group=option):
      $APP_CONFIG_GROUPS
      ${hydra.help.footer}
