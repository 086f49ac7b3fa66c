"""What an adviser is worth before the real GVFs learn anything, and how a bank chose among its advisers.

* **Zero-shot error**: the arm's advice -- the adviser's own predictions on the real stream (the mean of the members'
  for an ensemble; the bank's online-weighted prediction for the bank arms) -- against the same ideal and mask as the
  real GVFs' learning curves, normalised as they are: ``adviser/zero_shot_nrmse/<gvf>``.
* **An online signal that needs no ideal**: the RMS of the advice's TD errors over the first seconds, as a share of
  b times the cumulant's range (``gvf.evaluation.td_error_ratio``): ``adviser/td_error_<s>s/<gvf>``.  A user can
  read it on the robot before any return has completed.
* **The bank's weights** over time (``bank/weight/<i>`` MLflow curves), the hypothesis on top at the end, and how
  fast the weights settled: ``bank/settle_s``, the time after which the member on top no longer changes.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from gvf.evaluation import nrmse, td_error_ratio

__all__ = ["advice", "zero_shot_metrics", "adviser_ids", "settle_step", "bank_summary", "weight_points"]


def advice(topology, Y: np.ndarray, real_names: Sequence[str], advisers: list, table) -> np.ndarray | None:
    """(T, len(real_names)) predictions of the arm's advice, or None for an arm without advisers.  A bank arm's is its
    combination layer's output (``bank_<gvf>``); otherwise the advisers' frozen predictions (their mean)."""
    if not advisers:
        return None
    bank = [f"bank_{n}" for n in real_names]
    if all(b in topology.names for b in bank):
        return Y[:, [topology.names.index(b) for b in bank]]
    preds = [a.predict_table({s: table[s] for s in a.signals}) for a in advisers]
    mean = np.mean(preds, axis=0)
    # adviser GVF names are adv_<question>_<steps>: map them onto the real GVFs'
    names = [n[len("adv_"):] if n.startswith("adv_") else n for n in advisers[0].names]
    return mean[:, [names.index(n) for n in real_names]]


def zero_shot_metrics(adv: np.ndarray, real_names: Sequence[str], details: dict, topology, steps: int,
                      seconds: float) -> dict:
    """``adviser/zero_shot_nrmse/<gvf>`` and ``adviser/td_error_<seconds>s/<gvf>`` (and their means over GVFs,
    ``adviser/zero_shot_nrmse`` and ``adviser/td_error_<seconds>s``)."""
    out = {}
    gvf = {g.name: g for g in topology.gvfs}
    tag = f"{seconds:g}s"
    for j, name in enumerate(real_names):
        d, g = details[name], gvf[name]
        out[f"adviser/zero_shot_nrmse/{name}"] = nrmse(adv[:, j], d["ideal"], d["mask"], scale=d["curve"].scale)
        c = np.asarray(d["signal"], dtype=float)
        lo, hi = topology.ranges[g.target]
        out[f"adviser/td_error_{tag}/{name}"] = td_error_ratio(adv[:, j], c, g.gamma, g.form, steps, hi - lo)
    for key in ("zero_shot_nrmse", f"td_error_{tag}"):
        vals = [v for k, v in out.items() if k.startswith(f"adviser/{key}/") and np.isfinite(v)]
        out[f"adviser/{key}"] = float(np.mean(vals)) if vals else float("nan")
    return out


def adviser_ids(advisers: list, uris: Sequence[str] = ()) -> list[str]:
    """How to find each adviser again: its URI if it was loaded from one, else its cache key (runs/cache/advisers/)."""
    if uris:
        return list(uris)
    return [str(a.meta.get("adviser_key", "?")) for a in advisers]


def settle_step(steps: np.ndarray, W: np.ndarray) -> int:
    """The first recorded step from which the member on top (largest weight, pool 0) never changes again."""
    top = W[:, :, 0].argmax(axis=1)
    changed = np.flatnonzero(top[1:] != top[:-1])  # the top changes between records k and k + 1
    return int(steps[changed[-1] + 1]) if changed.size else int(steps[0])


def bank_summary(steps: np.ndarray, W: np.ndarray, labels: Sequence[str], dt: float) -> tuple[dict, dict]:
    """(metrics, tags) of a bank's weights: ``bank/settle_s``, ``bank/top_weight``; tag ``bank_top`` (its hypothesis)."""
    top = int(W[-1, :, 0].argmax())
    return ({"bank/settle_s": settle_step(steps, W) * dt, "bank/top_weight": float(W[-1, top, 0])},
            {"bank_top": labels[top] if top < len(labels) else str(top)})


def weight_points(prefix: str, steps: np.ndarray, W: np.ndarray) -> list:
    """MLflow points ``<prefix>/<member>`` (pool 0) at the recorded steps."""
    return [(f"{prefix}/{i}", float(W[k, i, 0]), int(s)) for k, s in enumerate(steps) for i in range(W.shape[1])]
