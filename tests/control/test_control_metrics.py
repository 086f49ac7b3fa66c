"""Episode metrics against hand-counted references: collisions are bump onsets, binned per minute; a firing's false
alarm / prevented flags follow from what followed it and from the counterfactual."""
from __future__ import annotations

import math

import numpy as np

from transfer.control.metrics import episode_metrics, firing_table, minute_bins, onsets

DT = 0.015


def test_onsets_are_rising_edges_counted_by_a_plain_loop():
    rng = np.random.default_rng(0)
    b = rng.random(5000) < 0.1
    b[0] = True
    want = [k for k in range(len(b)) if b[k] and (k == 0 or not b[k - 1])]
    assert onsets(b).tolist() == want


def test_minutes_and_rates():
    n = int(round(150 / DT))  # 2.5 minutes
    minute, length = minute_bins(n, DT)
    assert minute[0] == 1 and minute[int(60 / DT) - 1] == 1 and minute[int(round(60 / DT))] == 2
    np.testing.assert_allclose(length, [1.0, 1.0, 0.5])
    bump = np.zeros(n, dtype=bool)
    for t_s in (1.0, 2.0, 70.0, 130.0, 131.0, 149.0):  # 2 in minute 1, 1 in 2, 3 in the half minute 3
        k = int(round(t_s / DT))
        bump[k:k + 5] = True
    m = episode_metrics(bump, DT, firing_table([], bump, np.zeros(n), 0.5, 33, DT))
    assert m["control/collisions"] == 6 and m["control/collisions_first_min"] == 2
    assert m["control/collisions_per_min/1"] == 2 and m["control/collisions_per_min/2"] == 1
    assert math.isclose(m["control/collisions_per_min/3"], 6.0)  # 3 in half a minute
    assert m["control/firings"] == 0 and m["control/false_alarms_per_min"] == 0
    assert math.isnan(m["control/first_prevented_s"])


def test_firings_false_alarms_and_prevented():
    n = int(round(120 / DT))
    bump = np.zeros(n, dtype=bool)
    bump[1000:1010] = True  # a bump 10 packets after the firing at 990: not prevented (it happened)
    bump[5000:5004] = True  # a firing in contact at 5001
    value = np.linspace(0, 1, n)
    firings = [{"k": 200, "cf_first": 12},    # forward would have bumped, nothing followed: prevented
               {"k": 990, "cf_first": 10},    # forward would have bumped, and it did bump: not prevented
               {"k": 4500, "cf_first": -1},   # forward would not have bumped within the horizon: false alarm
               {"k": 5001, "cf_first": 1},    # in contact
               {"k": 4200, "cf_first": -1}]   # no bump within the horizon either: a second false alarm
    f = firing_table(firings, bump, value, 0.5, 33, DT)
    assert f["prevented"].tolist() == [True, False, False, False, False]
    assert f["false_alarm"].tolist() == [False, False, True, False, True]
    assert f["in_contact"].tolist() == [False, False, False, True, False]
    assert f["bump_within_horizon"].tolist() == [False, True, False, True, False]
    assert f["t_s"].tolist() == [k * DT for k in (200, 990, 4500, 5001, 4200)]
    np.testing.assert_allclose(f["cf_first_s"].iloc[0], 12 * DT)
    m = episode_metrics(bump, DT, f)
    assert m["control/firings"] == 5 and m["control/false_alarms"] == 2
    assert math.isclose(m["control/false_alarms_per_min"], 2 / 2.0)
    assert m["control/prevented"] == 1 and math.isclose(m["control/first_prevented_s"], 200 * DT)
    assert m["control/false_alarms_per_min/2"] == 2 and m["control/false_alarms_per_min/1"] == 0
    # without the counterfactual the false alarms are unknown, not zero
    g = firing_table([{"k": 200, "cf_first": None}], bump, value, 0.5, 33, DT)
    assert math.isnan(episode_metrics(bump, DT, g)["control/false_alarms_per_min"])


def test_would_have_bumped_is_counted_once_per_approach_and_contact_firings_apart():
    """An approach runs from the end of one contact episode to the end of the next; the firings out of contact whose
    counterfactual bumped count once per approach; firings in contact are counted apart.  Reference: a plain walk
    over the packets that numbers the approaches as it goes."""
    rng = np.random.default_rng(8)
    n = 6000
    bump = np.zeros(n, dtype=bool)
    for start in (700, 2000, 2040, 4100):  # four contact episodes (2000 and 2040 are two: the bumper opens between)
        bump[start:start + 20] = True
    ks = sorted(rng.choice(n - 40, size=40, replace=False).tolist()) + [705, 2045]  # two firings surely in contact
    firings = [{"k": k, "cf_first": int(rng.choice([-1, 5, 20]))} for k in sorted(set(ks))]
    f = firing_table(firings, bump, np.zeros(n), 0.5, 33, DT)
    approach_of, a = [], 0
    for k in range(n):  # the approach a packet belongs to: contact episodes ended at or before it
        if k > 0 and bump[k - 1] and not bump[k]:
            a += 1
        approach_of.append(a)
    assert f["approach"].tolist() == [approach_of[x["k"]] for x in firings]
    hit = {approach_of[x["k"]] for x in firings if x["cf_first"] > 0 and not bump[x["k"]]}
    n_hit = sum(1 for x in firings if x["cf_first"] > 0 and not bump[x["k"]])
    m = episode_metrics(bump, DT, f)
    assert m["control/cf_bump_approaches"] == len(hit) < n_hit == m["control/cf_bump_firings"]
    assert m["control/firings_in_contact"] == sum(bool(bump[x["k"]]) for x in firings) >= 2
    assert m["control/firings_per_min"] == len(firings) / (n * DT / 60)


def test_collision_causes_by_hand():
    """Three onsets built by hand, horizon 3: at k=4 the reflex decided packet 2 -> in_response; at k=10 the
    behaviour drove forward from 7 with the prediction at most 0.4 < 0.5 -> missed; at k=16 the behaviour was
    turning at 15 -> other; the same forward approach with the prediction at 0.6 (no firing) -> other."""
    from transfer.control.metrics import collision_causes

    n = 20
    bump = np.zeros(n, bool)
    bump[[4, 5, 10, 16]] = True
    by = np.zeros(n, int)
    by[2] = 1
    action = np.zeros(n, int)
    action[15] = 2
    value = np.full(n, 0.1)
    value[8] = 0.4
    got = collision_causes(bump, by, action, value, 0.5, 3, 0.015)
    assert list(got["k"]) == [4, 10, 16] and list(got["cause"]) == ["in_response", "missed", "other"]
    assert got["max_value"].iloc[1] == 0.4 and (got["minute"] == 1).all()
    value[8] = 0.6
    assert list(collision_causes(bump, by, action, value, 0.5, 3, 0.015)["cause"]) == ["in_response", "other", "other"]
