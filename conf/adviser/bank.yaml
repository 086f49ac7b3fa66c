# adviser=bank: one frozen adviser per scene hypothesis (adviser.bank.scenes x adviser.bank.arenas; the experiment
# names them), combined online by how well each predicts the real stream (gvf.mixture.Hedge); the real GVFs take
# the bank's weighted prediction as a prior whose weight starts at 1 (transfer/sim2real/bank.py, topology.py)
arm: bank
uri: null
ensemble_size: 3
tiles: 8
register: true
