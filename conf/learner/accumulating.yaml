# TD(lambda) with accumulating traces (Sherstan & Pilarski, Eq. 3).
trace: accumulating
lam: 0.9
alpha: 0.1
form: cumulative
dtype: float64
