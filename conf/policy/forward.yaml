# "If I keep driving forward": pi(forward | s) = 1 in every state.  Off-policy questions about it (will I bump
# within ~0.5 s if I keep going?) weigh each logged step by rho = pi(A_t)/mu(A_t) = 1/mu on forward steps, 0 else.
name: forward
kind: fixed
probs: {forward: 1.0}
description: keep driving forward
