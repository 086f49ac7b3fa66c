# TD(lambda) with replacing traces.
trace: replacing
lam: 0.9
alpha: 0.1
form: cumulative
dtype: float64
