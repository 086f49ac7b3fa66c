# TD(lambda) with per-weight adaptive step sizes: Autostep (Mahmood et al. 2012) extended to TD(lambda) as in
# Kearney et al.'s AutoStep-normalised TIDBD (arXiv:1804.03334, 1903.03252); gvf/learners/autostep.py.
# alpha is the initial step size (normalised by ||phi||_0 as for the fixed learner); meta_rate is Autostep's mu,
# tau its normaliser time constant.
trace: accumulating
lam: 0.9
alpha: 0.1
form: cumulative
dtype: float64
step_size: autostep
meta_rate: 0.01
tau: 10000.0
