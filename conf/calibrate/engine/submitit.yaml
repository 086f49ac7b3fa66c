# calibrate/engine=submitit (short: engine=submitit): each CMA-ES generation's robot candidates are jobs of a submitit
# executor, one map_array per generation (transfer/sim2real/calibration/engine.py), with the settings of the Hydra
# launchers (conf/hydra/launcher/submitit_*.yaml).  The same seed gives the same result as engine=local.
#   cluster=local   the jobs are subprocesses of this machine (the SLURM path: pickled calls and results in `folder`)
#   cluster=slurm   one SLURM job array per generation; run the calibration itself on a login node or in a job:
#     python -m transfer.calibrate ... engine=submitit calibrate.engine.cluster=slurm \
#         calibrate.engine.slurm.partition=cpu calibrate.engine.slurm.account=def-mylab
#   cluster=debug   in this process, one after the other (for a debugger)
name: submitit
cluster: local
folder: ${paths.root}/calibrate/submitit/%j   # job files and logs (%j: the job id); on SLURM a shared file system
jobs_per_generation: null   # the candidates of a generation in this many jobs; null: one job per candidate on
                            # slurm, n_jobs jobs (all cores for -1) on local and debug
timeout_min: 60             # per job (a candidate takes seconds with objective=statistics, minutes with prediction)
cpus_per_task: 1            # a candidate is single-threaded (one PyBullet client)
mem_gb: 4
slurm:                      # submitit's slurm_<key> parameters (null: not given to sbatch)
  partition: null           # e.g. cpu, standard, compute
  account: null             # e.g. def-mylab
  qos: null
  array_parallelism: 64     # at most this many jobs of a generation's array at once
  setup: null               # shell lines run before each job, e.g.
                            # ["module load python/3.11", "source .venv/bin/activate"]
  additional_parameters: {}  # any other sbatch option, e.g. {constraint: cascade}
keep_jobs: false            # true: keep every finished job's files (pickled call and result, logs); a failed job keeps
                            # them anyway, and its error names them
