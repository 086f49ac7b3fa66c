"""Active feature indices are a set: both learners refuse a repeated index (the autostep kernel runs without bounds
checks, and a repeat left one of its scratch slots unset), and accept any order of distinct indices."""
import numpy as np
import pytest

from gvf.learners import AutostepHorde, Horde
from gvf.learners.gtd import GTDHorde
from gvf.learners.reference import PlainHorde

LEARNERS = {"horde": Horde, "autostep": AutostepHorde, "gtd": GTDHorde}


@pytest.mark.parametrize("kind", sorted(LEARNERS))
@pytest.mark.parametrize("where", ["active_t", "active_tp1", "predict"])
def test_a_repeated_active_index_is_refused(kind, where):
    h = LEARNERS[kind](20, np.array([0.5, 0.9]), lam=0.9, alpha=0.1)
    good, dup = np.array([1, 4, 7]), np.array([1, 4, 4, 7])
    with pytest.raises(ValueError, match=rf"{where if where != 'predict' else 'active'} repeats active feature index 4"):
        if where == "predict":
            h.predict(dup)
        else:
            h.update(dup if where == "active_t" else good, dup if where == "active_tp1" else good, [1.0, 0.0])
    assert h.t == 0  # refused before any change


@pytest.mark.parametrize("kind", sorted(LEARNERS))
def test_any_order_of_distinct_indices_is_the_same_feature_vector(kind):
    """Shuffled active indices give the same learning as sorted ones, and the plain dense loop (a set is a set)."""
    rng = np.random.default_rng(3)
    n, gam = 30, np.array([0.0, 0.8, 0.95])
    a = LEARNERS[kind](n, gam, lam=0.9, alpha=0.2)
    b = LEARNERS[kind](n, gam, lam=0.9, alpha=0.2)
    plain = PlainHorde(n, gam, 0.9, 0.2)
    rows = [rng.choice(n, size=rng.integers(1, 6), replace=False) for _ in range(200)]
    c = rng.normal(size=(200, 3))
    for t in range(199):
        a.update(np.sort(rows[t]), np.sort(rows[t + 1]), c[t + 1])
        b.update(rows[t], rows[t + 1], c[t + 1])
        if kind == "horde":
            plain.update(rows[t], rows[t + 1], c[t + 1])
    np.testing.assert_allclose(a.weights, b.weights, rtol=0, atol=1e-12)
    if kind == "horde":
        np.testing.assert_allclose(a.weights, plain.weights, rtol=0, atol=1e-9)
