# The behaviour itself (on-policy): pi = mu, so rho = 1 at every step, whatever the behaviour (or a reflex that
# took over) did.
name: behaviour
kind: behaviour
description: the behaviour that recorded the log (on-policy)
