# Primary config of `python -m transfer.calibrate` (transfer/sim2real/calibration/): fit the robot's simulator parameters to real robot
# logs, each log's scene (wall distance) profiled out.
#   python -m transfer.calibrate experiment=lightbump_transfer real.path=A.txt,B.txt budget=49 seed=0 \
#       out=conf/sim/domain/calibrated_robot.yaml [objective=prediction]
# The simulator (`sim`), the real-log mapping (`real`) and (objective=prediction) the questions, features and
# advisers' learner come from the experiment; what is fitted from the `calibrate` group
# (conf/calibrate/lightbump.yaml), the objective from its `objective` group (conf/calibrate/objective/).
defaults:
  - experiment: lightbump_transfer
  - calibrate: lightbump
  - tracking: sqlite
  - _self_

seed: 0                   # CMA-ES seed (and the simulator seed of every candidate unless calibrate.sim_seed)
budget: 49                # robot candidates in all, the nominal one included (each simulates its scene profile)
out: conf/sim/domain/calibrated_robot.yaml   # the domain file; its stem is the domain's name (sim/domain=<stem>)
plot: runs/calibrate/calibration_overlay.png   # before/after overlay (also an MLflow artifact); null: none
n_jobs: -1                # parallel robot candidates (engine=local: joblib/loky workers); -1: all cores
checkpoint_dir: ${paths.cache}/calibrations   # the search's state after each generation, calib-<key>.ckpt.pkl:
                          # a killed run resumes from it when run again (removed once the domain file is written);
                          # null: no checkpoint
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
    app_name: transfer.sim2real.calibration
    header: |
      transfer.sim2real.calibration: fit the robot's simulator parameters (calibrate.params domain.*, with ranges) jointly to real
      robot logs by CMA-ES, each log's scene (calibrate.params arena.*: the wall distance) fitted per log for every
      robot candidate (a grid, then refinement).  Writes a robot domain usable as sim/domain=<name>, with its
      provenance in comments and the per-log scenes in scene_fit: (informational); each calibration is an MLflow run
      (tag stage=calibrate) with the objective per candidate, the fitted parameters and a before/after overlay.
    footer: |
      Settings (key=value):
        real.path=A.txt,B.txt      the real logs to fit (a list: real.path=[A.txt,B.txt] works too); their layout
                                   is the experiment's `real` mapping (real=clemson_lightbump, real.format=...)
        objective=prediction       what is minimised (short for calibrate/objective=prediction): statistics (the
                                   default: signal statistics) or prediction (the zero-shot NRMSE on the logs of an
                                   adviser for the experiment's questions trained in the simulation;
                                   calibrate.objective.session_s: simulated seconds per adviser, default the
                                   experiment's transfer.sim_duration_s)
        budget=49                  robot candidates in all (the nominal one included)
        seed=0                     CMA-ES seed: the same seed gives the same result, for any n_jobs
        out=conf/sim/domain/calibrated_robot.yaml   the domain file written (name = file stem)
        plot=PATH.png              the before/after overlay figure (plot=null: none)
        n_jobs=-1                  parallel robot candidates (-1: all cores)
        engine=submitit            where the candidates run (short for calibrate/engine=submitit; default local):
                                   calibrate.engine.cluster=local|slurm|debug, calibrate.engine.slurm.partition=...,
                                   calibrate.engine.timeout_min=, .mem_gb=, .jobs_per_generation=
                                   (conf/calibrate/engine/; docs/calibration.md: on a SLURM cluster)
        checkpoint_dir=DIR         the search's state after each generation (calib-<key>.ckpt.pkl): the same command
                                   resumes a killed calibration from its last generation; checkpoint_dir=null: none
        calibrate=lightbump        what is fitted (conf/calibrate/*.yaml; write your own file for another set);
                                   +calibrate.params.<path>=[low,high] adds or changes a range
        calibrate.scene_search.grid=5, calibrate.scene_search.refine=2   each log's scene: grid points per scene
                                   parameter, then refinement levels (resolution range / (grid - 1) / 2^refine)
        calibrate.max_s=10         use the first 10 s of each log only
        calibrate.popsize=, calibrate.sigma0=, calibrate.sim_seed=   CMA-ES population, step size, sim seed
        calibrate.converge={tol:0.002,patience:5}   stop once the best improved by <= 0.2 % over the last 5
                                   generations (budget: the most it may spend); the result says if it converged
        calibrate.objective.weights.{quantile,acf,xcorr,wheels}=W    terms of the statistics objective
        calibrate.evaluate_on=[C.txt,D.txt]   after fitting, report nominal vs calibrated on these logs too
        tracking=sqlite|server|none, tracking.uri=sqlite:////tmp/x.db   MLflow store
        sim/arena=corner, sim/robot=..., sim.duration_s is set from the logs (or the objective's session)
      Example:
        python -m transfer.calibrate experiment=lightbump_transfer real.path=../shared/real/clemson-roomba-lightbump/LightBump_R3_wall_1.txt,../shared/real/clemson-roomba-lightbump/LightBump_R6_wall_1.txt budget=49 calibrate.popsize=8 seed=0 n_jobs=2 out=conf/sim/domain/my_robot.yaml
        python -m transfer.app experiment=lightbump_transfer sim/domain=my_robot adviser=frozen real.path=...
    template: |
      ${hydra.help.header}
      Config groups (choose with group=option):
      $APP_CONFIG_GROUPS
      ${hydra.help.footer}
