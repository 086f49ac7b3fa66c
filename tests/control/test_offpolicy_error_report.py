"""The off-policy error study's results file (python -m transfer.experiments.reflex_control offpolicy-error):
its numbers are the mean and 95 % t-interval over seeds, computed here by hand, and its figure switches to a log
scale when one setting diverges (so the others stay readable)."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from transfer.control import plots
from transfer.experiments.reflex_control import offpolicy_error_report


def _seed(seed, values):
    return {"seed": seed, "packets": 40000, "period_s": 0.015, "gamma": 0.97, "horizon": 200, "every": 200,
            "samples": 199, "scale": 0.3, "mean_return": 0.25, "collisions": 150,
            "settings": {lab: {"nrmse": v, "nrmse_from_minute_2": v * 0.9, "bias": v - 1.0, "n": 199,
                               "minutes": {"1": {"nrmse": v * 1.1}, "2": {"nrmse": v}}}
                         for lab, v in values.items()}}


def test_the_table_is_the_mean_and_t_interval_over_seeds(tmp_path, monkeypatch):
    values = {"beta=0 lambda=0.5": [0.8, 0.7, 0.9], "beta=0.2 lambda=0.5": [50.0, 80.0, 120.0]}
    results = [_seed(40 + i, {k: v[i] for k, v in values.items()}) for i in range(3)]
    seen = {}
    real_save = plots.save_figure

    def save(fig, path):
        seen["scale"] = fig.axes[0].get_yscale()
        return real_save(fig, path)

    monkeypatch.setattr(plots, "save_figure", save)
    md = offpolicy_error_report(results, "python -m transfer.experiments.reflex_control offpolicy-error --seeds 40 41 42",
                                tmp_path / "report")
    table = pd.read_csv(tmp_path / "report.csv").set_index("setting")
    t975 = 4.302652729911275  # Student's t, 2 degrees of freedom, 97.5 %
    for lab, v in values.items():
        x = np.array(v)
        half = t975 * x.std(ddof=1) / math.sqrt(3)
        assert table.loc[lab, "nrmse"] == pytest.approx(x.mean())
        assert (table.loc[lab, "nrmse_low"], table.loc[lab, "nrmse_high"]) == pytest.approx((x.mean() - half,
                                                                                              x.mean() + half))
        assert table.loc[lab, "nrmse_min_1"] == pytest.approx(1.1 * x.mean())
        assert table.loc[lab, "bias"] == pytest.approx(x.mean() - 1.0)
    text = md.read_text()
    assert "offpolicy-error --seeds 40 41 42" in text and "Seeds 40, 41, 42" in text
    assert f"| beta=0 lambda=0.5 | 3 | {np.mean(values['beta=0 lambda=0.5']):.3f}" in text
    assert (tmp_path / "report_nrmse_per_minute.png").is_file() and (tmp_path / "report.json").is_file()
    assert seen["scale"] == "log"  # 100x apart: a linear axis would flatten the good settings


def test_a_linear_scale_when_the_settings_are_close(tmp_path, monkeypatch):
    seen = {}
    monkeypatch.setattr(plots, "save_figure", lambda fig, path: seen.setdefault("scale", fig.axes[0].get_yscale()))
    curves = {lab: {"minute": [1, 2], "mean": m, "low": [np.nan] * 2, "high": [np.nan] * 2, "n": 1}
              for lab, m in {"a": [0.8, 0.7], "b": [1.4, 1.5]}.items()}
    plots.plot_prediction_error(tmp_path / "x.png", curves, "t")
    assert seen["scale"] == "linear"
