# adviser=frozen: own features + the tile-coded output of one frozen sim-trained adviser
arm: frozen
uri: null              # an existing adviser instead of training one: a folder, runs:/RUN_ID/adviser or models:/NAME/VERSION
ensemble_size: 3
tiles: 8
register: true
