# adviser=warm_start: own features; weights initialised from the sim-trained GVFs
arm: warm_start
uri: null              # an existing adviser instead of training one: a folder, runs:/RUN_ID/adviser or models:/NAME/VERSION
ensemble_size: 3
tiles: 8
register: true
