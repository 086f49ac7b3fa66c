# adviser=safe: the bank arm beside GVFs learning from scratch; the arm predicts their online combination, with prior
# weight adviser.bank.scratch_prior on learning from scratch (gvf/mixture.py says what that guarantees)
arm: safe
uri: null
ensemble_size: 3
tiles: 8
register: true
