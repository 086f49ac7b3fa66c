"""The growing bank's trigger (transfer.sim2real.growth) against plain loops written from its equations, and against
two cases whose answer is known: an exact combination explains everything, a constant one nothing."""
import numpy as np
import pytest

from transfer.sim2real.growth import completed_targets, explained_online, trigger_step


def _plain(y, c, gamma, b, h, window, width, eps):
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
            err = sum((y[s, j] - G[s, j]) ** 2 for s in S)
            energy = sum(G[s, j] ** 2 for s in S) + window * (eps * width[j]) ** 2
            vals.append(1 - err / energy)
        if vals:
            E[t] = np.mean(vals)
    return G, E


def test_equals_the_plain_loop():
    rng = np.random.default_rng(3)
    T = 200
    gamma, b, h = np.array([0.5, 0.9]), np.array([1.0, 0.1]), np.array([2, 10])
    y, c = rng.uniform(0, 1, (T, 2)), rng.uniform(0, 1, (T, 2))
    width = np.array([2.0, 1.0])
    G_ref, E_ref = _plain(y, c, gamma, b, h, 15, width, 0.05)
    np.testing.assert_allclose(completed_targets(y, c, gamma, b, h), G_ref, rtol=0, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(explained_online(y, c, gamma, b, h, 15, width, 0.05), E_ref, rtol=0, atol=1e-9,
                               equal_nan=True)


def test_causal_a_change_after_t_leaves_e_t_alone():
    rng = np.random.default_rng(4)
    y, c = rng.uniform(0, 1, (120, 1)), rng.uniform(0, 1, (120, 1))
    E = explained_online(y, c, 0.8, 1.0, 5, 10)
    y2, c2 = y.copy(), c.copy()
    y2[61:], c2[61:] = 9.0, -3.0
    E2 = explained_online(y2, c2, 0.8, 1.0, 5, 10)
    np.testing.assert_array_equal(E[:61], E2[:61])
    assert not np.allclose(E[70:], E2[70:], equal_nan=True)


def test_an_exact_combination_explains_all_and_predicting_zero_nothing():
    """y = the discounted sum of future cumulants (the h-step target's fixed point on a known stream: computed
    backwards), so every target equals y: E = 1; predicting 0: E = the floor's share, F / (sum G^2 + F), about 0;
    predicting a wall where there is none (cumulants 0, predictions 1, so every target is gamma^h, the bootstrap):
    E = 1 - (1 - g)^2 / (g^2 + (eps r)^2) with g = gamma^h, < 0."""
    rng = np.random.default_rng(5)
    T, gamma = 400, 0.75
    c = rng.uniform(0, 1, (T, 1))
    v = np.zeros((T, 1))
    for t in range(T - 2, -1, -1):
        v[t] = c[t + 1] + gamma * v[t + 1]
    np.testing.assert_allclose(explained_online(v, c, gamma, 1.0, 4, 20)[30:], 1.0, atol=1e-9)
    E0 = explained_online(np.zeros((T, 1)), c, gamma, 1.0, 4, 20, width=4.0, eps=0.01)
    assert np.nanmax(E0) < 0.01 and np.nanmin(E0) > 0
    E_none = explained_online(np.ones((T, 1)), np.zeros((T, 1)), gamma, 1.0, 4, 20, width=4.0, eps=0.01)
    g = gamma ** 4
    np.testing.assert_allclose(E_none[30:], 1 - (1 - g) ** 2 / (g ** 2 + 0.04 ** 2), atol=1e-9)
    assert np.nanmax(E_none[30:]) < 0


def test_trigger_step_and_checks():
    e = np.array([np.nan, 0.9, -0.5, 0.8, -0.1, 0.3])
    assert trigger_step(e, 0, 0.0) == 2 and trigger_step(e, 3, 0.0) == 4 and trigger_step(e, 5, 0.0) is None
    with pytest.raises(ValueError, match="window must be >= 1"):
        explained_online(np.zeros((5, 1)), np.zeros((5, 1)), 0.5, 1.0, 2, 0)
    with pytest.raises(ValueError, match="y and c must be"):
        completed_targets(np.zeros((5, 1)), np.zeros((4, 1)), 0.5, 1.0, 2)


# ------------------------------------------------------------------------------ the bank that grows, end to end
@pytest.fixture(scope="module")
def far_wall_log(tmp_path_factory):
    """A 24-s stream of the robot spinning 0.42 m from a wall (the nominal robot): a scene the test's bank, one
    hypothesis at 0.15 m, does not cover."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("grow") / "wall042.parquet"
    subprocess.run([sys.executable, "-m", "sim.record", "robot=create2", "arena=wall", "behaviour=spin_constant",
                    "domain=nominal", "duration_s=24", "seed=3", "sim.arena.walls.0.distance=0.42", "progress=false",
                    f"out={out}"], check=True, capture_output=True)
    return out


def _grow_setup(compose, tmp_path, log, *extra, arm="bank"):
    from transfer.config import adviser_plan, transfer_inputs
    from transfer.experiments.transfer import load_real
    from transfer.infra.tracking import Tracker
    from transfer.sim2real import obtain_advisers, question_table

    cfg = compose("experiment=lightbump_transfer", f"adviser={arm}", "real=shipped", f"real.path={log}",
                  "sim/domain=nominal", "progress=false", f"paths.root={tmp_path}", "transfer.sim_duration_s=20",
                  "adviser.bank.scenes={arena.walls.*.distance:[0.15]}", "adviser.bank.arenas=[wall]",
                  "adviser.bank.also=[]", "adviser.bank.grow.enabled=true", "adviser.bank.grow.window_s=3",
                  "adviser.bank.grow.min_s=3", "adviser.bank.grow.fit_min_s=5",
                  "adviser.bank.grow.scenes={arena.walls.*.distance:[0.15,0.3,0.42]}",
                  "adviser.bank.grow.arenas=[wall]", "adviser.bank.grow.behaviours=[spin_constant]",
                  "adviser.bank.grow.also=[]", "adviser.bank.grow.session_s=20", "adviser.bank.grow.latency_s=2",
                  *extra)
    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg, inputs.arm)
    log_table, _, _ = load_real(cfg)
    table, ranges = question_table(log_table, inputs.questions, inputs.features, str(log))
    tracker = Tracker(cfg.tracking.uri, "t", enabled=False)
    advisers, _ = obtain_advisers(inputs, plan, tracker)
    return inputs, plan, log_table, table, ranges, advisers, tracker


def test_a_bank_that_does_not_cover_the_scene_grows_the_right_member_causally(compose, tmp_path, far_wall_log):
    """The bank (one adviser, wall at 0.15 m) explains nothing of a stream 0.42 m from a wall: the trigger fires
    after min_s, the fit picks 0.42 m among the candidates the bank lacks (0.30, 0.42; 0.15 is the bank's own), the
    member joins latency_s after the fit; before it joins the bank's output is its one adviser's prediction exactly;
    after, the combination moves to it.  And it is causal: a stream changed after the fit's end gives the same
    trigger, fit and join, and the same bank output until the join."""
    from transfer.sim2real.growth import grow_bank
    from transfer.sim2real.topology import arm_topology

    inputs, plan, log_table, table, ranges, advisers, tracker = _grow_setup(compose, tmp_path, far_wall_log)
    assert len(advisers) == 1
    grown_advisers, grown = grow_bank(inputs, plan, advisers, table, log_table, ranges, tracker)
    (m,) = grown.members
    assert m["hypothesis"].endswith("walls.*.distance=0.42") and m["fit_candidates"] == 2, m
    assert m["trigger_s"] >= 3.0 and m["explained_at_trigger"] < 0.0 and m["fit_at_s"] >= 5.0 - 0.05
    t = log_table["t"].to_numpy() - log_table["t"].iloc[0]
    join = grown.awake_from[1]
    assert t[join - 1] < m["fit_at_s"] + 2.0 <= t[join] and abs(m["joined_s"] - t[join]) < 1e-9
    assert (len(grown_advisers), grown.slots) == (2, 0)

    topo, hordes, _ = arm_topology(inputs, list(table), ranges, grown_advisers, plan.bank, grown.awake_from,
                                   grown.slots)
    res = topo.run(table, hordes=hordes)
    col = {n: i for i, n in enumerate(topo.names)}
    bank = [col[n] for n in topo.names if n.startswith("bank_")]
    adv0 = [col[n.replace("bank_", "adv0_", 1)] for n in topo.names if n.startswith("bank_")]
    np.testing.assert_allclose(res.predictions[:join][:, bank], res.predictions[:join][:, adv0], rtol=0, atol=1e-12)
    steps, W = res.mixture_weights["bank"]
    assert W[steps >= join][-1, 1, 0] > 0.9  # the grown member leads at the end
    # the real GVFs: those that had the bank as their prior keep it (exactly the bank arm without growth, at every
    # step); the scored ones are those until the join, then their combination with the GVFs that start there
    ctrl_topo, ctrl_hordes, ctrl_real = arm_topology(inputs, list(table), ranges, advisers, plan.bank)
    ctrl = ctrl_topo.run(table, hordes=ctrl_hordes).predictions
    ccol = {n: i for i, n in enumerate(ctrl_topo.names)}
    withbank = [col[f"withbank_{n}"] for n in ctrl_real]
    np.testing.assert_allclose(res.predictions[:, withbank], ctrl[:, [ccol[n] for n in ctrl_real]], rtol=0,
                               atol=1e-10)
    scored = [col[n] for n in ctrl_real]
    np.testing.assert_allclose(res.predictions[:join][:, scored], ctrl[:join][:, [ccol[n] for n in ctrl_real]],
                               rtol=0, atol=1e-10)
    grown_gvfs = [col[f"withgrown0_{n}"] for n in ctrl_real]
    np.testing.assert_allclose(res.predictions[join][grown_gvfs], res.predictions[join][bank], rtol=0, atol=1e-12)

    # causality: the stream after the fit's end replaced by another scene's
    fit_at = int(np.searchsorted(t, m["fit_at_s"]))
    changed = {k: v.copy() for k, v in table.items()}
    for k, v in changed.items():
        if k.startswith("light_bump") or k.startswith("q/"):
            v[fit_at + 1:] = v[fit_at + 1:][::-1]
    log2 = log_table.copy()
    for k in log2.columns:
        if k.startswith("light_bump"):
            log2.loc[fit_at + 1:, k] = log2[k].to_numpy()[fit_at + 1:][::-1]
    adv2, grown2 = grow_bank(inputs, plan, advisers, changed, log2, ranges, tracker)
    assert grown2.awake_from == grown.awake_from and grown2.members[0]["hypothesis"] == m["hypothesis"]
    topo2, hordes2, _ = arm_topology(inputs, list(changed), ranges, adv2, plan.bank, grown2.awake_from, grown2.slots)
    res2 = topo2.run(changed, hordes=hordes2)
    np.testing.assert_allclose(res2.predictions[:fit_at + 1], res.predictions[:fit_at + 1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("arm", ["bank", "safe"])
def test_a_live_bank_joined_while_the_stream_plays_is_the_offline_grown_topology(compose, tmp_path, far_wall_log, arm):
    """arm_topology(..., pending=1) with Pending.join at step J while the stream plays step by step gives, step for
    step, what the offline topology of the bank that grew with its member awake from J gives (Topology.run): every
    GVF, except the empty slot's own outputs before J (0 live; the member's, asleep, offline)."""
    from transfer.sim2real.topology import arm_topology

    inputs, plan, log_table, table, ranges, advisers, tracker = _grow_setup(compose, tmp_path, far_wall_log, arm=arm)
    T, J = len(log_table), 700
    member = advisers[0].__class__(**{**vars(advisers[0]), "weights": advisers[0].weights * 0.5 + 0.01})
    off = arm_topology(inputs, list(table), ranges, advisers + [member], plan.bank, [0, J], 0)
    ref = off.topology.run(table, hordes=off.hordes).predictions
    live = arm_topology(inputs, list(table), ranges, advisers, plan.bank, pending=1)
    assert live.topology.names == off.topology.names and live.pending.slots == 1
    run = live.topology.online(live.hordes)
    signals = live.topology.used_signals()
    Y = []
    for t in range(T):
        if t == J:
            assert live.pending.join(run, member, J) == 0
        Y.append(run.step({k: table[k][t] for k in signals}))
    Y = np.asarray(Y)
    col = {n: i for i, n in enumerate(off.topology.names)}
    slot = [col[n] for n in col if n.startswith("adv1_")]
    rest = [j for j in range(len(col)) if j not in slot]
    np.testing.assert_allclose(Y[:, rest], ref[:, rest], rtol=0, atol=1e-10)
    np.testing.assert_allclose(Y[J:, slot], ref[J:, slot], rtol=0, atol=1e-10)
    scored = [col[n] for n in off.real_names]
    assert np.abs(Y[J + 1:, scored] - Y[J + 1:, [col[f"withbank_{n}"] for n in off.real_names]]).max() > 1e-6
    with pytest.raises(ValueError, match="every slot of the bank"):
        live.pending.join(run, member, T + 5)


def test_live_growth_fed_chunk_by_chunk_triggers_fits_and_joins_as_the_offline_growth(compose, tmp_path,
                                                                                   far_wall_log):
    """transfer.live.growth.LiveGrowth fed the stream in chunks of random sizes (as the live learner learns them):
    its E_t is the offline one computed on the whole stream (bank_explained of the bank with its slot asleep), the
    trigger and the fit's end are the offline rule's, the worker process fits 0.42 m, and the member joins at the
    first step learned after its result; the predictions are then those of the offline topology with that join."""
    from transfer.live.growth import LiveGrowth
    from transfer.sim2real.growth import bank_explained, trigger_step
    from transfer.sim2real.topology import arm_topology

    inputs, plan, log_table, table, ranges, advisers, tracker = _grow_setup(compose, tmp_path, far_wall_log)
    G, T, dt = plan.bank.grow, len(log_table), 0.015
    ref_bank = arm_topology(inputs, list(table), ranges, advisers, plan.bank, [0, T + 1], slots=1, bank_only=True)
    res = ref_bank.topology.run(table, hordes=ref_bank.hordes)
    bcol = [i for i, n in enumerate(ref_bank.topology.names) if n.startswith("bank_")]
    gv = {g.name: g for g in ref_bank.topology.gvfs}
    c = np.stack([table[gv[ref_bank.topology.names[j]].target] for j in bcol], axis=1)
    E_ref = bank_explained(res.predictions[:, bcol], c, ref_bank.hordes[1], int(round(G.window_s / dt)))
    t_star = trigger_step(E_ref, int(round(G.min_s / dt)), G.explained)
    fit_at = max(t_star, int(round(G.fit_min_s / dt)))

    live = arm_topology(inputs, list(table), ranges, advisers, plan.bank, pending=1)
    run = live.topology.online(live.hordes)
    signals = live.topology.used_signals()
    growth = LiveGrowth(inputs, plan, live.topology, run, live.pending, dt)
    try:
        growth.warm_up()
        rng = np.random.default_rng(7)
        t, Y, join, waited = 0, [], None, False
        while t < T:
            n = min(int(rng.integers(1, 300)), T - t)
            Yc = np.asarray([run.step({k: table[k][i] for k in signals}) for i in range(t, t + n)])
            growth.after(log_table.iloc[t:t + n], {k: v[t:t + n] for k, v in table.items()}, Yc, run)
            Y.append(Yc)
            t += n
            if waited and join is None:  # the chunk after the result came: it joins at the next step learned
                join = t
            if growth.job is not None:  # the worker's result before the next chunk is learned
                growth.job[0].wait(timeout=300)
                waited = True
    finally:
        growth.close()
    Y = np.concatenate(Y)
    (m,) = growth.members
    assert m["join_step"] == join and growth.pending.joined == [join]
    E = growth.explained()
    np.testing.assert_allclose(E[:join], E_ref[:join], rtol=0, atol=1e-9, equal_nan=True)
    assert (m["trigger_s"], m["fit_at_s"]) == (t_star * dt, fit_at * dt) and join > fit_at
    assert m["hypothesis"].endswith("walls.*.distance=0.42") and m["fit_candidates"] == 2, m
    off = arm_topology(inputs, list(table), ranges, advisers + growth.advisers, plan.bank, [0, join], 0)
    ref = off.topology.run(table, hordes=off.hordes).predictions
    col = {n: i for i, n in enumerate(off.topology.names)}
    rest = [j for n, j in col.items() if not n.startswith("adv1_")]
    np.testing.assert_allclose(Y[:, rest], ref[:, rest], rtol=0, atol=1e-10)
    assert growth.metrics()["grow/n_new"] == 1.0 and growth.summary()["join_steps"] == [join]


def test_a_bank_that_covers_the_scene_does_not_grow(compose, tmp_path, far_wall_log):
    """The same stream with the bank's one hypothesis at 0.42 m: the bank explains its targets, no trigger."""
    from transfer.sim2real.growth import grow_bank

    inputs, plan, log_table, table, ranges, advisers, tracker = _grow_setup(
        compose, tmp_path, far_wall_log, "adviser.bank.scenes={arena.walls.*.distance:[0.42]}")
    grown_advisers, grown = grow_bank(inputs, plan, advisers, table, log_table, ranges, tracker)
    assert grown.members == [] and grown.slots == 1 and len(grown_advisers) == 1
    assert grown.awake_from == [0, len(log_table) + 1]


def test_grow_settings_are_checked_naming_the_key(compose):
    from transfer.config import adviser_plan

    for bad, key in (("adviser.bank.grow.window_s=0", "window_s"), ("adviser.bank.grow.max_new=0", "max_new"),
                     ("adviser.bank.grow.latency_s=-1", "latency_s")):
        with pytest.raises(ValueError, match=f"adviser.bank.grow.{key}"):
            adviser_plan(compose("experiment=lightbump_transfer", "adviser=bank", "adviser.bank.grow.enabled=true",
                                 bad))
