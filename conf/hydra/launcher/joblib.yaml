# hydra/launcher=joblib: plain local parallelism, one process per job (loky).  n_jobs=2 fits this 2-core machine;
# raise it on a bigger one (hydra.launcher.n_jobs=8).
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 2
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
