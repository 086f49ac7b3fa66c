"""AutostepHorde (Autostep TD(lambda)) against a plain per-weight loop, against Horde at meta_rate = 0, and on a
prediction problem whose answer is known in closed form."""
import numpy as np
import pytest

from gvf.learners import DivergenceError, Horde, make_learner
from gvf.learners.autostep import DEFAULT_META_RATE, AutostepHorde
from gvf.learners.reference import PlainAutostepHorde

FORMS = ["cumulative", "instantaneous"]


def _stream(rng, n_features, T, n_active=(2, 7)):
    return [rng.choice(n_features, size=rng.integers(*n_active), replace=False) for _ in range(T + 1)]


@pytest.mark.parametrize("form", FORMS)
def test_equals_plain_per_weight_loop(form):
    rng = np.random.default_rng(FORMS.index(form))
    nf, T = 24, 1200
    gamma = np.array([0.0, 0.5, 0.9, 0.99, 0.8])
    lam = np.array([0.9, 0.0, 0.9, 1.0, 0.5])
    alpha = np.array([0.1, 0.5, 2.0, 0.3, 0.05])  # 2.0: the overshoot bound M_t > 1 is exercised
    mu, tau = np.array([0.05, 0.1, 0.02, 0.3, 0.1]), np.array([100.0, 1e4, 10.0, 1e3, 50.0])
    h = AutostepHorde(nf, gamma, lam, alpha, form=form, meta_rate=mu, tau=tau)
    ref = PlainAutostepHorde(nf, gamma, lam, alpha, mu, tau, form=form)
    phis = _stream(rng, nf, T)
    for t in range(T):
        if t == 600:  # an unrelated transition in the middle
            phis[t] = rng.choice(nf, size=4, replace=False)
        c = rng.normal(size=gamma.size)
        np.testing.assert_allclose(h.update(phis[t], phis[t + 1], c), ref.update(phis[t], phis[t + 1], c),
                                   rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(h.weights, ref.weights, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(h.step_sizes, ref.step_sizes, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(h.predict(phis[-1]), ref.predict(phis[-1]), rtol=1e-10, atol=1e-10)
    # the step sizes did adapt (up and down), so the comparison covers the adaptation
    assert h.step_sizes.max() > 1.2 * alpha.max() or h.step_sizes.min() < 0.8 * alpha.min()
    assert np.any(h.step_sizes > alpha[:, None] * 1.05) and np.any(h.step_sizes < alpha[:, None] * 0.95)


@pytest.mark.parametrize("form", FORMS)
def test_meta_rate_zero_is_the_fixed_step_horde(form):
    rng = np.random.default_rng(10 + FORMS.index(form))
    nf, T = 40, 2500
    gamma = np.array([0.0, 0.5, 0.9, 0.99, 0.8, 0.95])
    lam = np.array([0.9, 0.0, 0.9, 0.9, 0.5, 0.8])
    alpha = rng.uniform(0.02, 0.15, size=gamma.size)
    a = AutostepHorde(nf, gamma, lam, alpha, form=form, meta_rate=0.0)
    h = Horde(nf, gamma, lam, alpha, trace="accumulating", form=form)
    phis = _stream(rng, nf, T, n_active=(3, 9))  # ||phi||_0 varies: the normalisation must match Horde's
    for t in range(T):
        c = rng.normal(size=gamma.size)
        np.testing.assert_allclose(a.update(phis[t], phis[t + 1], c), h.update(phis[t], phis[t + 1], c),
                                   rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(a.weights, h.weights, rtol=1e-9, atol=1e-11)
    np.testing.assert_array_equal(a.step_sizes, np.broadcast_to(alpha[:, None], a.step_sizes.shape))


def test_overshoot_bound_keeps_a_huge_alpha_finite():
    # alpha = 50 makes the fixed-step Horde diverge; Autostep's M_t (Eqs. 6-7) caps the effective step at 1.
    act = [np.array([0, 1]), np.array([1, 2])]
    h = Horde(3, np.array([0.5]), lam=0.9, alpha=50.0)
    with pytest.raises(DivergenceError):
        for t in range(2000):
            h.update(act[t % 2], act[(t + 1) % 2], [1.0])
    a = AutostepHorde(3, np.array([0.5]), lam=0.9, alpha=50.0, meta_rate=0.0)
    for t in range(2000):
        a.update(act[t % 2], act[(t + 1) % 2], [1.0])
    # the fixed point of cumulative TD on this two-state cycle: v(0) = v(1) = 1 / (1 - 0.5) = 2
    assert np.all(np.isfinite(a.weights)) and a.step_sizes.max() < 50.0
    np.testing.assert_allclose(a.predict(act[0]), [2.0], rtol=1e-6)


def cyclic_task(T, P=10, gamma=0.9, sigma=1.0, seed=0):
    """A deterministic cycle of P phases with tabular (one-hot) features and a noisy cumulant
    c_{t+1} = s(p_{t+1}) + sigma N(0, 1).  The ideal prediction E[sum_k gamma^k c_{t+1+k}] is known in closed form:
    v(p) = sum_{j<P} gamma^j s((p + 1 + j) mod P) / (1 - gamma^P)."""
    rng = np.random.default_rng(seed)
    s = np.sin(2 * np.pi * np.arange(P) / P) + (np.arange(P) < 3)
    phase = np.arange(T + 1) % P
    c = s[phase] + sigma * rng.normal(size=T + 1)
    v = np.array([sum(gamma ** j * s[(p + 1 + j) % P] for j in range(P)) for p in range(P)]) / (1 - gamma ** P)
    return [np.array([p]) for p in phase], c, v[phase]


def rmse_second_half(learner, act, C, ideal):
    """RMSE of every GVF's prediction against the ideal over the second half of the stream; C[t] holds the
    cumulants of every GVF."""
    T = len(act) - 1
    err = np.zeros(learner.n_gvf)
    for t in range(T):
        if t >= T // 2:
            err += (learner.predict(act[t]) - ideal[t]) ** 2
        learner.update(act[t], act[t + 1], C[t + 1])
    return np.sqrt(err / (T - T // 2))


def test_tracks_the_known_answer_as_well_as_the_best_fixed_alpha():
    # 4 noise seeds share the phase sequence (hence the feature stream): every (alpha, seed) is one GVF of one learner.
    T, gamma, lam, S = 10_000, 0.9, 0.9, 4  # (the best fixed alpha depends on T: the target is stationary)
    tasks = [cyclic_task(T, gamma=gamma, seed=s) for s in range(S)]
    act, ideal = tasks[0][0], tasks[0][2]
    C = np.stack([task[1] for task in tasks], axis=1)  # (T + 1, S)
    grid = np.geomspace(0.001, 1.0, 13)  # the fixed-alpha sweep, a log grid
    fixed = rmse_second_half(Horde(10, np.full(grid.size * S, gamma), lam, np.repeat(grid, S)), act,
                             np.tile(C, (1, grid.size)), ideal).reshape(grid.size, S).mean(axis=1)
    best = int(np.argmin(fixed))
    assert 2 < best < grid.size - 1, f"the best fixed alpha must be inside the grid: {dict(zip(grid, fixed))}"
    small, large = 2, grid.size - 1  # alpha = 0.0032 (30x too small) and 1.0 (far too large)
    assert fixed[small] > 3 * fixed[best] and fixed[large] > 3 * fixed[best]
    # runs: (small, mu = 0.1), (large, mu = 0.1), (small, default mu), (large, default mu); S seeds each
    starts = np.repeat(grid[[small, large, small, large]], S)
    mus = np.repeat([0.1, 0.1, DEFAULT_META_RATE, DEFAULT_META_RATE], S)
    auto = rmse_second_half(AutostepHorde(10, np.full(starts.size, gamma), lam, starts, meta_rate=mus), act,
                            np.tile(C, (1, 4)), ideal).reshape(4, S).mean(axis=1)
    info = f"autostep {auto}, fixed {dict(zip(grid.round(4), fixed.round(3)))}"
    # mu = 0.1 (the rate this 10^4-step horizon needs): started 30x too small, Autostep ends within 1.25x of the
    # best fixed alpha's error (measured: 1.17x) and far below its starting alpha's (measured: 0.26x)
    assert auto[0] <= 1.25 * fixed[best], info
    assert auto[0] <= 0.4 * fixed[small], info
    # started far too large, it more than halves the error of its starting alpha (measured: 0.38x) but, lowering
    # step sizes slowly in this noisy task, does not reach the best fixed alpha (measured: 4.7x): a known limit
    assert auto[1] <= 0.5 * fixed[large], info
    # the default mu = 0.01 ([A]'s value) adapts in the right direction from both sides, but ~10x more slowly
    # (measured: 0.71x and 0.78x of the starting alpha's error, 3.3x and 9.5x the best fixed alpha's)
    assert auto[2] <= 0.85 * fixed[small] and auto[3] <= 0.85 * fixed[large], info
    # without adaptation (meta_rate = 0) the same learner is exactly as poor as its starting alpha
    no_meta = rmse_second_half(AutostepHorde(10, np.full(S, gamma), lam, grid[small], meta_rate=0.0), act, C, ideal)
    np.testing.assert_allclose(no_meta.mean(), fixed[small], rtol=1e-9)


def test_zero_alpha_is_frozen_and_interface():
    rng = np.random.default_rng(3)
    act = _stream(rng, 12, 200)
    a = AutostepHorde(12, np.array([0.5, 0.9]), alpha=0.0, names=["a", "b"])
    a.weights = w0 = rng.normal(size=(2, 12))
    for t in range(200):
        a.update(act[t], act[t + 1], rng.normal(size=2))
    np.testing.assert_array_equal(a.weights, w0)
    assert np.all(a.alpha == 0) and a.t == 200 and a.n_gvf == 2 and a.trace == "accumulating"
    assert a.hyperparameters()["meta_rate"] == [DEFAULT_META_RATE] * 2
    with pytest.raises(ValueError, match="trace must be 'accumulating'"):
        AutostepHorde(3, [0.5], trace="replacing")
    with pytest.raises(ValueError, match="meta_rate must be >= 0"):
        AutostepHorde(3, [0.5], meta_rate=-1)
    with pytest.raises(IndexError, match="outside"):
        a.update(np.array([0, 12]), np.array([1]), [0.0, 0.0])


def test_divergence_names_gvf_and_step():
    a = AutostepHorde(3, np.array([0.5, 0.9]), names=["calm", "wild"])
    with pytest.raises(DivergenceError, match=r"GVF 'wild' diverged at step 0"):
        a.update(np.array([0, 1]), np.array([1, 2]), [1.0, np.inf])


def test_save_load_roundtrip_and_no_pickle(tmp_path):
    rng = np.random.default_rng(2)
    a = AutostepHorde(20, np.array([0.75, 0.875]), lam=np.array([0.9, 0.5]), alpha=0.2, form="instantaneous",
                      names=["a_4", "a_8"], meta_rate=0.05, tau=500.0)
    act = _stream(rng, 20, 300)
    cs = rng.normal(size=(300, 2))
    for t in range(150):
        a.update(act[t], act[t + 1], cs[t])
    a.save(tmp_path / "auto")
    b = AutostepHorde.load(tmp_path / "auto")
    np.testing.assert_array_equal(b.weights, a.weights)
    np.testing.assert_array_equal(b.step_sizes, a.step_sizes)
    assert (b.form, b.names, b.t) == ("instantaneous", ["a_4", "a_8"], 150)
    np.testing.assert_array_equal(b.tau, a.tau)
    a.reset_traces()  # a loaded learner starts a new stream: so must the original, to continue identically
    for t in range(150, 300):
        np.testing.assert_array_equal(a.update(act[t], act[t + 1], cs[t]), b.update(act[t], act[t + 1], cs[t]))
    np.savez(tmp_path / "evil.npz", weights=np.array([object()], dtype=object))
    (tmp_path / "evil.json").write_text((tmp_path / "auto.json").read_text())
    with pytest.raises(ValueError, match="cannot read"):
        AutostepHorde.load(tmp_path / "evil")


def test_make_learner():
    kw = dict(lam=0.9, alpha=0.1, trace="accumulating", form="cumulative", dtype=np.float64, names=None)
    assert isinstance(make_learner(10, np.array([0.5]), **kw), Horde)
    a = make_learner(10, np.array([0.5]), step_size="autostep", meta_rate=0.02, tau=100.0, **kw)
    assert isinstance(a, AutostepHorde) and a.meta_rate[0] == 0.02 and a.tau[0] == 100.0
    with pytest.raises(ValueError, match="learner.step_size"):
        make_learner(10, np.array([0.5]), step_size="adam", **kw)
    with pytest.raises(ValueError, match="learner.trace=accumulating"):
        make_learner(10, np.array([0.5]), step_size="autostep", **{**kw, "trace": "true_online"})


def test_float32_tracks_float64_and_load_learner(tmp_path):
    from gvf.learners import load_learner

    rng = np.random.default_rng(11)
    nf, T = 30, 1500
    act = _stream(rng, nf, T)
    g = np.array([0.0, 0.75, 0.97])
    a64, a32 = (AutostepHorde(nf, g, 0.9, 0.1, dtype=d) for d in (np.float64, np.float32))
    for t in range(T):
        c = rng.uniform(0, 1, 3)
        a64.update(act[t], act[t + 1], c)
        a32.update(act[t].astype(np.int32), act[t + 1].astype(np.int32), c)
    assert a32.weights.dtype == np.float32
    np.testing.assert_allclose(a32.weights, a64.weights, atol=2e-4 * np.abs(a64.weights).max())
    a64.save(tmp_path / "a")
    Horde(nf, g).save(tmp_path / "h")
    assert isinstance(load_learner(tmp_path / "a"), AutostepHorde)
    assert type(load_learner(tmp_path / "h")) is Horde
