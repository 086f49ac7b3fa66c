# Defaults for every layer's features that do not set their own.
tilings: 4
tiles: 8
pair_tiles: null
history: 0
