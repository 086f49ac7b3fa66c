# Off-policy GVFs: GTD(lambda) with importance sampling (Maei 2011; TDC at lam = 0), gvf/learners/gtd.py.
# Accumulating traces and fixed step sizes only; alpha and beta (the secondary weights' step size) are both
# normalised by ||phi||_0.  Until the experiments pass rho = pi/mu, every update is on-policy (rho = 1).
trace: accumulating
lam: 0.9
alpha: 0.1
form: cumulative
dtype: float64
step_size: fixed
algorithm: gtd
beta: 0.05
