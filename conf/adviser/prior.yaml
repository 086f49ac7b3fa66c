# adviser=prior: own features + the tile-coded adviser outputs + the adviser's prediction as a prior whose weight
# starts at 1: the real GVF begins by copying the adviser (as warm start does) and learns a correction; the weight
# learns too, so an adviser that is wrong on this robot can be overruled (transfer/sim2real/arms.py, LayerDef.prior)
arm: prior
uri: null              # an existing adviser instead of training one: a folder, runs:/RUN_ID/adviser or models:/NAME/VERSION
ensemble_size: 3
tiles: 8
register: true
