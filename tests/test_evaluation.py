import numpy as np
import pytest

from gvf.evaluation import ideal_prediction, learning_curve, nrmse, steps_to_within, summarize_curve, valid_mask


@pytest.mark.parametrize("form", ["cumulative", "instantaneous"])
def test_ideal_prediction_against_brute_force(form):
    rng = np.random.default_rng(0)
    T = 80
    c = rng.normal(size=(T, 3))
    gammas = np.array([0.0, 0.75, 0.97])
    got = ideal_prediction(c, gammas, form)
    for j, g in enumerate(gammas):
        brute = np.array([sum(g ** k * c[t + k + 1, j] for k in range(T - t - 1)) for t in range(T)])
        if form == "instantaneous":
            brute *= 1 - g
        np.testing.assert_allclose(got[:, j], brute, atol=1e-12)
    np.testing.assert_allclose(ideal_prediction(c[:, 1], 0.75, form), got[:, 1])


def test_ideal_of_constant_is_geometric_sum():
    G = ideal_prediction(np.ones(2000), 0.9)
    assert G[0] == pytest.approx(10.0, rel=1e-9)  # 1 / (1 - gamma)
    assert ideal_prediction(np.ones(2000), 0.9, "instantaneous")[0] == pytest.approx(1.0)


def test_valid_mask_drops_truncated_tail():
    T, g = 1000, 0.9
    m = valid_mask(T, g, eps=0.01)
    # gamma^(T-1-t) <= 0.01  <=>  T-1-t >= log(0.01)/log(0.9) = 43.7
    assert m[: T - 44].all() and not m[T - 44 + 1:].any()
    assert valid_mask(10, 0.0)[:-1].all() and not valid_mask(10, 0.0)[-1]


def test_learning_curve_windows_by_plain_loop():
    rng = np.random.default_rng(1)
    T, w = 1003, 100
    ideal = rng.normal(size=T)
    pred = ideal + rng.normal(scale=np.linspace(1, 0.1, T))
    mask = rng.uniform(size=T) > 0.1
    lc = learning_curve(pred, ideal, mask, w)
    scale = np.std(ideal[mask])
    for i, start in enumerate(range(0, T, w)):
        sl = slice(start, start + w)
        e = (pred[sl] - ideal[sl])[mask[sl]]
        assert lc.rmse[i] == pytest.approx(np.sqrt(np.mean(e ** 2)))
        assert lc.nrmse[i] == pytest.approx(np.sqrt(np.mean(e ** 2)) / scale)
    assert lc.steps[-1] == T - 1 and len(lc.steps) == 11
    assert nrmse(pred, ideal, mask, start=500) == pytest.approx(
        np.sqrt(np.mean((pred[500:] - ideal[500:])[mask[500:]] ** 2)) / scale)


def test_steps_to_within_and_summary():
    from gvf.evaluation import LearningCurve
    y = np.array([1.0, 0.5, 0.3, 0.21, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2])
    lc = LearningCurve(steps=np.arange(1, 11) * 100 - 1, rmse=y, nrmse=y, scale=1.0)
    # final = 0.2; within 10 % from the 4th window on (0.21 <= 0.22), which starts at step 300
    assert steps_to_within(lc) == 300
    s = summarize_curve(lc, checkpoints=[150, 5000])
    assert s["auc"] == pytest.approx(y.mean()) and s["at_150"] == 0.5 and "at_5000" not in s
