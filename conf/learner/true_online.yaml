# True online TD(lambda) with dutch traces (van Seijen & Sutton 2014; the paper's ref. [18]).
trace: true_online
lam: 0.9
alpha: 0.1
form: cumulative
dtype: float64
