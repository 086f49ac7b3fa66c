"""The arm's topology on the real stream (Fig. 6): the frozen advisers (alpha = 0) whose outputs are features, then the
real GVFs over their own features (+ the tile-coded adviser outputs; warm-started from the adviser; with the adviser's
prediction as a prior), as the arm (``transfer.sim2real.arms``) says."""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from gvf.topology import FeatureSignal, LayerDef, MixtureDef, Topology, gvf_name
from transfer.sim2real.inputs import TransferInputs
from transfer.sim2real.questions import question_groups

__all__ = ["ArmTopology", "arm_topology", "Pending", "NEVER"]


#: the step of a member that has not joined (yet): later than any stream
NEVER = 2 ** 62


@dataclass
class Pending:
    """The members a live bank may still grow (``arm_topology(..., pending=K)``): slot k is bank member ``n0 + k``
    (GVF rows ``(n0 + k) * per_member ...`` of the ``advisers`` layer, weights 0 until it joins), its real GVFs the
    layer ``withgrown<k>``, and member ``real_offset + k`` of the scored combination ``real``; all asleep (step
    :data:`NEVER`) until :meth:`join`."""

    n0: int
    slots: int
    per_member: int
    real_offset: int
    joined: list = field(default_factory=list)  # the step each slot joined at, in order

    def join(self, online, adviser, step: int) -> int:
        """The next slot's member ``adviser`` joins the bank at ``step`` (later than every step ``online`` has run):
        its weights, its bank member awake, its real GVFs learning and their member of the scored combination
        awake, all from ``step`` -- the run is then that of the topology built offline with these join steps
        (:func:`_grown_topology`, tested); returns the slot."""
        k = len(self.joined)
        if k >= self.slots:
            raise ValueError(f"grow: every slot of the bank ({self.slots}) has joined")
        step = int(step)
        rows = np.arange((self.n0 + k) * self.per_member, (self.n0 + k + 1) * self.per_member)
        online.set_weights("advisers", rows, adviser.weights)
        online.wake("bank", self.n0 + k, step)
        online.start(f"withgrown{k}", step)
        online.wake("real", self.real_offset + k, step)
        self.joined.append(step)
        return k


@dataclass
class ArmTopology:
    topology: Topology
    hordes: list  # one learner per layer, weights set (frozen advisers, warm start)
    real_names: list  # the real GVFs (the last layer), the ones scored
    pending: Optional[Pending] = None  # a live bank that may grow: its slots (arm_topology(..., pending=K))

    def __iter__(self):  # topo, hordes, real_names = arm_topology(...)
        return iter((self.topology, self.hordes, self.real_names))


def arm_topology(inputs: TransferInputs, columns: Sequence[str], ranges: dict, advisers: list,
                 bank=None, awake_from: Sequence[int] | None = None, slots: int = 0,
                 bank_only: bool = False, pending: int = 0) -> ArmTopology:
    """Layers for a real log with the learning-table ``columns`` and their ``ranges``; the learners, weights set.
    ``bank`` (a :class:`transfer.sim2real.bank.BankPlan`): how the bank arms combine (needed for them).  A bank that
    grows (:mod:`transfer.sim2real.growth`): ``slots`` more members after the advisers, not yet trained (their
    weights 0), and ``awake_from`` the first step of each member (the advisers' and the slots'); ``bank_only``: the
    advisers and their combination only, no real GVFs (what the growth's trigger reads).  ``pending``: a bank that
    may grow while a live stream plays, when is not known yet -- the topology of a bank that grew, with ``pending``
    slots asleep from the start (the members, their real GVFs and their place in the scored combination), to be
    joined by :meth:`Pending.join` (``ArmTopology.pending``)."""
    if inputs.arm.bank:
        if bank is None:
            raise ValueError(f"adviser={inputs.arm.name}: the bank's combination settings are needed (adviser.bank)")
        if pending:
            if awake_from is not None or slots or bank_only:
                raise ValueError("arm_topology: pending slots (a live bank) come without awake_from, slots and "
                                 "bank_only")
            return _live_grown_topology(inputs, columns, ranges, advisers, bank, int(pending))
        return _bank_topology(inputs, columns, ranges, advisers, bank, awake_from, slots, bank_only)
    if awake_from is not None or slots or bank_only or pending:
        raise ValueError(f"adviser={inputs.arm.name}: awake_from, slots, bank_only and pending are for the bank arms")
    arm, questions = inputs.arm, inputs.questions
    fed = advisers if arm.feeds_outputs else []
    layers = []
    own = copy.deepcopy(inputs.features)
    for i, adv in enumerate(fed):
        adv.check_signals(list(columns), "the real log")
        layers.append(LayerDef(f"adviser{i}", adv.features_def(), question_groups(questions, f"adv{i}_"), alpha=0.0,
                               lam=0.0))
        own.signals = list(own.signals) + [FeatureSignal(gvf_name(f"adv{i}_{q.name}", s), tiles=inputs.adviser_tiles)
                                           for q in questions for s in q.timescales]
    prior = [gvf_name(f"adv0_{q.name}", s) for q in questions for s in q.timescales] if arm.prior else []
    layers.append(LayerDef("real", own, question_groups(questions), prior=prior))
    topo = Topology(layers, recorded=list(columns), signal_ranges=ranges, learner=inputs.learner,
                    feature_defaults=inputs.feature_defaults)
    hordes = topo.build_hordes()
    for i, adv in enumerate(fed):
        adv.load_into(hordes[i], f"adviser {i}")
    if arm.warm_start:
        advisers[0].check_signals(list(columns), "the real log")
        advisers[0].load_into(hordes[-1], "warm start (the real GVFs' features must be transfer.features)")
    real_names = [g.name for g in topo.gvfs if g.layer == len(layers) - 1]
    return ArmTopology(topo, hordes, real_names)


def _mixture(combine, members: list, prior=None, awake_from=None) -> MixtureDef:
    eta = combine.eta if combine.eta == "adaptive" else float(combine.eta)
    return MixtureDef(members=members, pool=combine.pool, eta=eta, prior=prior, horizon=combine.horizon,
                      half_life=combine.half_life, control_variate=combine.control_variate,
                      awake_from=None if awake_from is None else [int(a) for a in awake_from])


def _bank_topology(inputs: TransferInputs, columns: Sequence[str], ranges: dict, advisers: list, bank,
                   awake_from=None, slots: int = 0, bank_only: bool = False) -> ArmTopology:
    """The bank arms (``transfer.sim2real.bank``):

    1. ``advisers``: every adviser of the bank, frozen, in one layer (they share the feature spec: the real GVFs' own
       features), GVFs ``adv<i>_<question>_<steps>``;
    2. ``bank``: their online combination (``MixtureDef``, ``bank.combine``), GVFs ``bank_<question>_<steps>``;
    3. the real GVFs over their own features with the bank's prediction as their prior (``LayerDef.prior``: it starts
       by copying the bank and learns a correction); for ``safe`` they are ``withbank_*``, and beside them
    4. ``scratch_*``, the same GVFs learning from scratch, and
    5. ``real``: the online combination of the two (``bank.safe``, prior weight ``bank.scratch_prior`` on scratch).
    The scored GVFs (the last layer's) are named as in every other arm."""
    arm, questions = inputs.arm, inputs.questions
    if not advisers:
        raise ValueError(f"adviser={arm.name}: the bank has no advisers (adviser.bank.scenes / arenas)")
    for adv in advisers:
        adv.check_signals(list(columns), "the real log")
    spec = advisers[0].spec
    if any(a.spec != spec for a in advisers[1:]):
        raise ValueError(f"adviser={arm.name}: the bank's advisers read different features; they must share one "
                         f"feature spec (transfer.features)")
    base = [gvf_name(q.name, s) for q in questions for s in q.timescales]
    n = len(advisers) + int(slots)
    if awake_from is not None and len(awake_from) != n:
        raise ValueError(f"adviser={arm.name}: awake_from gives {len(awake_from)} steps for {n} members")
    groups = [g for i in range(n) for g in question_groups(questions, f"adv{i}_")]
    layers = [LayerDef("advisers", advisers[0].features_def(), groups, alpha=0.0, lam=0.0),
              LayerDef("bank", groups=question_groups(questions, "bank_"),
                       mixture=_mixture(bank.combine, [[f"adv{i}_{b}" for b in base] for i in range(n)],
                                        awake_from=awake_from))]
    prior = [f"bank_{b}" for b in base]
    # the members that joined on this stream: advisers (not empty slots) awake from a step > 0, in joining order
    joins = [int(a) for a in (awake_from or [])[:len(advisers)] if a > 0]
    if joins and not bank_only:  # the bank grew: the real GVFs that read it as a prior are not switched mid-stream
        return _grown_topology(inputs, columns, ranges, advisers, bank, awake_from, slots, joins, base, groups,
                               len(advisers) - len(joins))
    if not bank_only and arm.scratch_member:
        layers += [LayerDef("withbank", copy.deepcopy(inputs.features), question_groups(questions, "withbank_"),
                            prior=prior),
                   LayerDef("scratch", copy.deepcopy(inputs.features), question_groups(questions, "scratch_")),
                   LayerDef("real", groups=question_groups(questions),
                            mixture=_mixture(bank.safe, [[f"scratch_{b}" for b in base], [f"withbank_{b}" for b in base]],
                                             prior=[bank.scratch_prior, 1.0 - bank.scratch_prior]))]
    elif not bank_only:
        layers.append(LayerDef("real", copy.deepcopy(inputs.features), question_groups(questions), prior=prior))
    topo = Topology(layers, recorded=list(columns), signal_ranges=ranges, learner=inputs.learner,
                    feature_defaults=inputs.feature_defaults)
    hordes = topo.build_hordes()
    h = hordes[0]
    _load_advisers(arm, hordes[0], advisers, slots)
    real_names = [g.name for g in topo.gvfs if g.layer == len(layers) - 1]
    return ArmTopology(topo, hordes, real_names)


def _load_advisers(arm, h, advisers: list, slots: int) -> None:
    """The frozen advisers' weights into the advisers layer ``h``, and 0 for the slots of members still to come."""
    stacked = np.concatenate([a.weights for a in advisers] + [np.zeros_like(advisers[0].weights)] * int(slots), axis=0)
    gammas = np.concatenate([a.gammas for a in advisers] + [advisers[0].gammas] * int(slots))
    if stacked.shape != (h.n_gvf, h.n_features) or not np.allclose(h.gamma, gammas):
        raise ValueError(f"adviser={arm.name}: the bank's advisers do not answer the questions' GVFs")
    h.weights = stacked


def _live_grown_topology(inputs, columns, ranges, advisers, bank, pending: int) -> ArmTopology:
    """:func:`_grown_topology` for a live stream: ``pending`` members that have not joined (asleep at
    :data:`NEVER`), with their ``withgrown<k>`` GVFs; ``ArmTopology.pending`` joins them."""
    for adv in advisers:
        adv.check_signals(list(columns), "the live stream")
    base = [gvf_name(q.name, s) for q in inputs.questions for s in q.timescales]
    n0 = len(advisers)
    groups = [g for i in range(n0 + pending) for g in question_groups(inputs.questions, f"adv{i}_")]
    out = _grown_topology(inputs, columns, ranges, advisers, bank, [0] * n0 + [NEVER] * pending, pending,
                          [NEVER] * pending, base, groups, n0)
    out.pending = Pending(n0=n0, slots=pending, per_member=len(base),
                          real_offset=2 if inputs.arm.scratch_member else 1)
    return out


def _grown_topology(inputs, columns, ranges, advisers, bank, awake_from, slots, joins, base, groups,
                    n0: int) -> ArmTopology:
    """A bank that grew on this stream (``transfer.sim2real.growth``): the real GVFs that had learned on the bank's
    prediction as a prior keep that prior (``bankold_``: the combination of the advisers it had before growing), and
    at each step a member joined, real GVFs begin that take the grown bank (``bank_``) as their prior
    (``withgrown<k>_``, ``LayerDef.start_step``: they start from its advice, with nothing learned yet); the scored
    GVFs combine them, a member joining late each (``bank.safe``'s combination; for ``safe`` beside learning from
    scratch, with prior ``scratch_prior`` on scratch and ``1 - scratch_prior`` on each of the others before
    normalising).  Switching the prior of GVFs that have learned a correction to it would throw that correction at
    the new advice."""
    arm, questions = inputs.arm, inputs.questions  # n0: the bank before it grew (the joined advisers come last)
    layers = [LayerDef("advisers", advisers[0].features_def(), groups, alpha=0.0, lam=0.0),
              LayerDef("bankold", groups=question_groups(questions, "bankold_"),
                       mixture=_mixture(bank.combine, [[f"adv{i}_{b}" for b in base] for i in range(n0)])),
              LayerDef("bank", groups=question_groups(questions, "bank_"),
                       mixture=_mixture(bank.combine, [[f"adv{i}_{b}" for b in base] for i in
                                                       range(len(advisers) + int(slots))], awake_from=awake_from)),
              LayerDef("withbank", copy.deepcopy(inputs.features), question_groups(questions, "withbank_"),
                       prior=[f"bankold_{b}" for b in base])]
    members, awake, prior = [[f"withbank_{b}" for b in base]], [0], [1.0 - bank.scratch_prior]
    for k, step in enumerate(joins):
        layers.append(LayerDef(f"withgrown{k}", copy.deepcopy(inputs.features),
                               question_groups(questions, f"withgrown{k}_"), prior=[f"bank_{b}" for b in base],
                               start_step=int(step)))
        members.append([f"withgrown{k}_{b}" for b in base])
        awake.append(int(step))
        prior.append(1.0 - bank.scratch_prior)
    if arm.scratch_member:
        layers.append(LayerDef("scratch", copy.deepcopy(inputs.features), question_groups(questions, "scratch_")))
        members, awake, prior = [[f"scratch_{b}" for b in base]] + members, [0] + awake, [bank.scratch_prior] + prior
    else:
        prior = None  # the bank arm: uniform over the real GVFs with the bank before and after it grew
    layers.append(LayerDef("real", groups=question_groups(questions),
                           mixture=_mixture(bank.safe, members, prior=prior, awake_from=awake)))
    topo = Topology(layers, recorded=list(columns), signal_ranges=ranges, learner=inputs.learner,
                    feature_defaults=inputs.feature_defaults)
    hordes = topo.build_hordes()
    _load_advisers(arm, hordes[0], advisers, slots)
    real_names = [g.name for g in topo.gvfs if g.layer == len(layers) - 1]
    return ArmTopology(topo, hordes, real_names)
