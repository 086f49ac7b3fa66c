"""The growing bank's trigger (transfer.sim2real.growth) against plain loops written from its equations, and against
two cases whose answer is known: an exact combination explains everything, a constant one nothing."""
import numpy as np
import pytest

from transfer.sim2real.growth import completed_targets, explained_online, trigger_step


def _plain(y, c, gamma, b, h, window):
    T, n = y.shape
    G = np.full((T, n), np.nan)
    for j in range(n):
        for s in range(T - h[j]):
            G[s, j] = sum(gamma[j] ** k * b[j] * c[s + k + 1, j] for k in range(h[j])) + gamma[j] ** h[j] * y[s + h[j], j]
    E = np.full(T, np.nan)
    for t in range(T):
        vals = []
        for j in range(n):
            last = t - h[j]  # the last target completed at t
            S = [s for s in range(last - window + 1, last + 1) if s >= 0 and np.isfinite(G[s, j])]
            if len(S) < window:
                continue
            g = np.array([G[s, j] for s in S])
            e = np.array([y[s, j] - G[s, j] for s in S])
            var = ((g - g.mean()) ** 2).sum()
            if var > 1e-12 * max(1.0, (g * g).sum()):
                vals.append(1 - (e ** 2).sum() / var)
        if vals:
            E[t] = np.mean(vals)
    return G, E


def test_equals_the_plain_loop():
    rng = np.random.default_rng(3)
    T = 200
    gamma, b, h = np.array([0.5, 0.9]), np.array([1.0, 0.1]), np.array([2, 10])
    y, c = rng.uniform(0, 1, (T, 2)), rng.uniform(0, 1, (T, 2))
    G_ref, E_ref = _plain(y, c, gamma, b, h, 15)
    np.testing.assert_allclose(completed_targets(y, c, gamma, b, h), G_ref, rtol=0, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(explained_online(y, c, gamma, b, h, 15), E_ref, rtol=0, atol=1e-9, equal_nan=True)


def test_causal_a_change_after_t_leaves_e_t_alone():
    rng = np.random.default_rng(4)
    y, c = rng.uniform(0, 1, (120, 1)), rng.uniform(0, 1, (120, 1))
    E = explained_online(y, c, 0.8, 1.0, 5, 10)
    y2, c2 = y.copy(), c.copy()
    y2[61:], c2[61:] = 9.0, -3.0
    E2 = explained_online(y2, c2, 0.8, 1.0, 5, 10)
    np.testing.assert_array_equal(E[:61], E2[:61])
    assert not np.allclose(E[70:], E2[70:], equal_nan=True)


def test_an_exact_combination_explains_all_and_a_constant_none():
    """y = the discounted sum of future cumulants (the h-step target's fixed point on a known stream: computed
    backwards), so every target equals y: E = 1; a constant prediction: E <= 0 (no better than the window's mean)."""
    rng = np.random.default_rng(5)
    T, gamma = 400, 0.75
    c = rng.uniform(0, 1, (T, 1))
    v = np.zeros((T, 1))
    for t in range(T - 2, -1, -1):
        v[t] = c[t + 1] + gamma * v[t + 1]
    E = explained_online(v, c, gamma, 1.0, 4, 20)
    np.testing.assert_allclose(E[30:], 1.0, atol=1e-9)
    E0 = explained_online(np.full((T, 1), v.mean()), c, gamma, 1.0, 4, 20)
    assert np.nanmax(E0) <= 1e-9


def test_trigger_step_and_checks():
    e = np.array([np.nan, 0.9, -0.5, 0.8, -0.1, 0.3])
    assert trigger_step(e, 0, 0.0) == 2 and trigger_step(e, 3, 0.0) == 4 and trigger_step(e, 5, 0.0) is None
    with pytest.raises(ValueError, match="window must be >= 2"):
        explained_online(np.zeros((5, 1)), np.zeros((5, 1)), 0.5, 1.0, 2, 1)
    with pytest.raises(ValueError, match="y and c must be"):
        completed_targets(np.zeros((5, 1)), np.zeros((4, 1)), 0.5, 1.0, 2)
