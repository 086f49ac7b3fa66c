# "If I stopped now": pi(stop | s) = 1.  Note: a behaviour that never stops (wander) gives such a question no data
# (rho = 0 at every step); it needs a behaviour, or a reflex, that stops now and then.
name: stop
kind: fixed
probs: {stop: 1.0}
description: stand still
