# adviser=none: the real GVFs learn from their own features only (the from-scratch baseline)
arm: none
uri: null              # an existing adviser instead of training one: a folder, runs:/RUN_ID/adviser or models:/NAME/VERSION
ensemble_size: 3
tiles: 8
register: true
