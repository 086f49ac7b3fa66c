# adviser=ensemble: own features + the outputs of several advisers from differently randomised simulations
arm: ensemble
uri: null              # an existing adviser instead of training one: a folder, runs:/RUN_ID/adviser or models:/NAME/VERSION
ensemble_size: 3
tiles: 8
register: true
