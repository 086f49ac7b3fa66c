"""TD(lambda) learners for general value functions (Sherstan & Pilarski, Sec. III)."""
from .horde import FORMS, TRACES, DivergenceError, Horde
from .timescale import gamma_from_steps, steps_from_gamma

__all__ = ["Horde", "DivergenceError", "TRACES", "FORMS", "gamma_from_steps", "steps_from_gamma"]
