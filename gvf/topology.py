"""Multilayer GVF topologies (Sherstan & Pilarski, Fig. 2).

A topology is an ordered list of layers.  A layer is one Horde: one feature vector shared by its groups, and each
group is one target signal at one or more timescales.  A layer's features may code recorded signals and the outputs
of GVFs of *earlier* layers (tile coded individually and in pairs, optional history); no recurrence, as in the
paper.  All layers learn online and simultaneously: at each step the layers are updated in order, and each reads
the current outputs of the layers before it.

GVF names are ``<group>_<timescale in steps>``, e.g. ``primary_s1_2``.

Off-policy GVFs (a question about a target policy pi other than the behaviour mu): a group names the recorded column
``rho`` holding rho_t = pi(A_t | S_t) / mu(A_t | S_t) (``gvf.policies``), and the layer's learner must be GTD(lambda)
(``learner.algorithm=gtd``): a TD(lambda) layer that learns is refused, since on-policy TD on off-policy data learns
about the behaviour, not pi (and may diverge).  Row t of the column is the ratio of the action that led from step t - 1
to step t (the log's convention: row t's ``action`` and ``mu`` belong to that transition), so the update on
phi_{t-1} -> phi_t with cumulant c_t takes rho from row t, as it takes c_t.  Frozen layers (alpha = 0) only predict
and need no rho; a mixture layer (Hedge) of off-policy GVFs reads rho too: its targets are per-decision
importance-sampled returns (``gvf.mixture``, "Off-policy GVFs").

Ranges for tile coding: a feature signal without explicit ``low``/``high`` takes the range of the recorded signal
(``signal_ranges``) or, for a GVF output, the range its prediction can take: the target's range times
1 / (1 - gamma) for a cumulative GVF, the target's range for an instantaneous one.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Callable, List, Mapping, Optional, Sequence

import numpy as np
from tqdm.auto import tqdm

from gvf.features import FeatureSpec, SignalRange
from gvf.learners import Horde, gamma_from_steps, make_learner
from gvf.mixture import CONTROL_VARIATES, Hedge

__all__ = ["FeatureSignal", "FeaturesDef", "GroupDef", "LayerDef", "LearnerDef", "MixtureDef", "TopologyError",
           "Topology", "TopologyResult", "OnlineRun", "gvf_name"]


class TopologyError(ValueError):
    """An invalid topology; the message names the layer, group or signal."""


@dataclass
class FeatureSignal:
    name: str
    low: Optional[float] = None
    high: Optional[float] = None
    tiles: Optional[int] = None
    single: bool = True


@dataclass
class FeaturesDef:
    signals: List[FeatureSignal] = field(default_factory=list)
    pairs: List[List[str]] = field(default_factory=list)
    all_pairs: bool = False  # code every pair of ``signals`` jointly
    tilings: Optional[int] = None
    tiles: Optional[int] = None  # default tiles of signals that do not set their own
    pair_tiles: Optional[int] = None
    history: Optional[int] = None


@dataclass
class GroupDef:
    name: str
    target: str
    timescales: List[float] = field(default_factory=list)  # in steps, n = 1 / (1 - gamma)
    gammas: Optional[List[float]] = None  # alternatively the gammas themselves
    # off-policy: the recorded column of rho_t = pi(A_t|S_t) / mu(A_t|S_t) for the group's target policy (None:
    # on-policy, rho = 1); GVFs whose groups name the same column share an eligibility trace in a GTD learner
    rho: Optional[str] = None


@dataclass
class LearnerDef:
    trace: str = "accumulating"
    lam: float = 0.9
    alpha: float = 0.1
    form: str = "cumulative"
    dtype: str = "float64"
    step_size: str = "fixed"  # fixed | autostep (per-weight adaptive step sizes, gvf/learners/autostep.py)
    meta_rate: float = 0.01  # autostep: meta step size mu
    tau: float = 1e4  # autostep: time scale of the normaliser
    algorithm: str = "td"  # td (on-policy TD(lambda)) | gtd (off-policy GTD(lambda), gvf/learners/gtd.py)
    beta: float = 0.05  # gtd: step size of the secondary weights w (units of alpha; gtd.DEFAULT_BETA says why)


@dataclass
class MixtureDef:
    """A layer that combines, instead of learning: each of its GVFs is the exponentially weighted average
    (``gvf.mixture.Hedge``) of the same GVF as predicted by several members -- outputs of earlier layers.
    ``members[m][j]`` names member m's output for the layer's j-th GVF (in the layer's GVF order)."""

    members: List[List[str]] = field(default_factory=list)
    pool: str = "all"  # "all" | "group" | "gvf": which GVFs share one weight per member
    eta: float | str = 1.0  # > 0, or "adaptive" (AdaHedge, gvf.mixture)
    prior: Optional[List[float]] = None  # prior weight per member (default uniform)
    horizon: Optional[str] = None  # the targets' horizon: "timescale" (None), "return" or a number of steps
    half_life: Optional[float] = None  # steps; None: no forgetting
    control_variate: Optional[str] = None  # off-policy targets: None | "member" | "combination" (gvf.mixture)
    # per member, the first step at which it takes part (None: all from step 0): a member that joins late, e.g. an
    # adviser trained while the stream plays (gvf.mixture, "Members that join late")
    awake_from: Optional[List[int]] = None
    record_every: int = 10  # keep the weights every this many steps (TopologyResult.mixture_weights)


@dataclass
class LayerDef:
    name: str
    features: FeaturesDef = field(default_factory=FeaturesDef)
    groups: List[GroupDef] = field(default_factory=list)
    # per-layer learner overrides (None: the experiment's learner)
    trace: Optional[str] = None
    lam: Optional[float] = None
    alpha: Optional[float] = None
    form: Optional[str] = None
    # a prior per GVF: outputs of earlier layers (one per GVF of this layer, in order) added to the prediction with
    # a weight that starts at `prior_weight` and learns by TD(lambda): y = w a + theta^T phi (see OnlineRun).  An
    # off-policy GVF (its group has `rho`) holds its prior's weight at `prior_weight`: theta then learns the residual
    # v_pi - w a by exact GTD(lambda) (OnlineRun._prior_update says why a learned w would not be)
    prior: List[str] = field(default_factory=list)
    prior_weight: float = 1.0
    # set for a combining layer (no features, no learner): its GVFs combine earlier outputs (MixtureDef)
    mixture: Optional[MixtureDef] = None
    # a learner that begins late: no update before this step (its weights stay as built, its traces 0), the first
    # on the transition start_step -> start_step + 1; e.g. real GVFs that start from an adviser that joined a bank
    # late (transfer.sim2real.growth).  0: from the start
    start_step: int = 0


def _horizon(h):
    """MixtureDef.horizon -> Hedge's: None -> "timescale"; "timescale" | "return"; a number of steps -> int."""
    if h is None or str(h) in ("timescale", "return"):
        return "timescale" if h is None else str(h)
    try:
        return int(h)
    except (TypeError, ValueError):
        raise TopologyError(f"topology: mixture horizon must be 'timescale', 'return' or a number of steps, got {h!r}") \
            from None


def gvf_name(group: str, steps: float) -> str:
    s = float(steps)
    return f"{group}_{int(round(s))}" if np.isfinite(s) and abs(s - round(s)) < 1e-9 else f"{group}_{s:g}"


def _given(*values):
    """The first value that is set (not None): an explicit 0 is kept, and refused by the check it reaches."""
    return next((v for v in values if v is not None), None)


@dataclass
class _GVF:
    name: str
    layer: int
    target: str
    gamma: float
    form: str
    rho: Optional[str] = None  # the rho column of an off-policy GVF


@dataclass
class TopologyResult:
    names: list
    predictions: np.ndarray  # (T, n_gvf): y_t = theta_t^T phi_t, the prediction made at step t
    hordes: list
    specs: list  # per layer its FeatureSpec (None for a mixture layer)
    clipped: dict  # signal -> number of clipped inputs, per layer "layer/signal"
    # per mixture layer name: (steps, weights (n_steps, n_members, n_pools)) every record_every steps
    mixture_weights: dict = field(default_factory=dict)


class _OfflineRows:
    """The active rows of a layer fed only by recorded signals, encoded chunk by chunk as the learning loop reaches
    them (memory O(chunk), not O(T)); the last ``history`` transform rows carry over between chunks, so the rows
    equal ``spec.encode_table(table)``.  Steps must be asked for in increasing order."""

    def __init__(self, spec: FeatureSpec, table: Mapping[str, np.ndarray], chunk: int = 4096):
        self.spec = spec
        self.values = spec.columns(table)  # (T, n_inputs), names and finiteness checked here
        self.chunk = max(int(chunk), spec.history + 1)
        self.a = self.b = 0
        self.rows = None
        self.tail = None

    def __getitem__(self, t: int) -> np.ndarray:
        if not self.a <= t < self.b:
            a = (t // self.chunk) * self.chunk
            if a != self.b:
                raise RuntimeError(f"_OfflineRows: step {t} asked out of order (encoded up to {self.b})")
            b = min(a + self.chunk, len(self.values))
            tr = self.spec.transform(self.values[a:b])
            full = np.concatenate([self.tail, tr]) if a else tr
            h = len(full) - len(tr)
            self.rows, self.a, self.b = self.spec.assemble(full)[h:], a, b
            self.tail = full[len(full) - self.spec.history:]
        return self.rows[t - self.a]


class Topology:
    """Validated layers, ready to run on a signal table (:meth:`run`) or one sample at a time (:meth:`online`).

    Args:
      layers: the layer definitions in order.
      recorded: names of the recorded signals available.
      signal_ranges: (low, high) of recorded signals, for feature ranges and GVF output ranges.
      learner: default learner settings.
      feature_defaults: default tilings / tiles / pair_tiles / history for features that do not set them.
    """

    def __init__(self, layers: Sequence[LayerDef], recorded: Sequence[str], signal_ranges: Mapping[str, Sequence[float]],
                 learner: LearnerDef = LearnerDef(), feature_defaults: Optional[dict] = None):
        self.layers = list(layers)
        self.recorded = list(recorded)
        self.learner = learner
        fd = {"tilings": 4, "tiles": 8, "pair_tiles": None, "history": 0}
        fd.update({k: v for k, v in (feature_defaults or {}).items() if v is not None})
        if not self.layers:
            raise TopologyError("topology: no layers")
        try:
            self.ranges = {k: (float(v[0]), float(v[1])) for k, v in signal_ranges.items()}
        except (TypeError, ValueError, IndexError, KeyError) as e:
            raise TopologyError(f"topology: signal_ranges must map each signal to (low, high) numbers, got "
                                f"{dict(signal_ranges)} ({e})") from None
        self.gvfs: list[_GVF] = []
        self.specs: list[FeatureSpec] = []
        self.layer_gvfs: list[list[int]] = []
        self.layer_learners: list[LearnerDef] = []
        # every GVF name -> (layer index, layer name), to tell "later layer" from "unknown" in messages
        self._all_outputs = {gvf_name(g.name, s): (i, L.name) for i, L in enumerate(self.layers) for g in L.groups
                             for s in (g.timescales or [])}
        self._out_layer: dict[str, int] = {}  # outputs of the layers built so far
        for li, L in enumerate(self.layers):
            if not L.groups:
                raise TopologyError(f"topology: layer '{L.name}' has no groups")
            self.layer_learners.append(self._layer_learner(L))
            self.specs.append(None if L.mixture is not None else self._build_features(li, L, fd))
            self.layer_gvfs.append(self._build_gvfs(li, L))
            self._check_policies(li, L)
            self._check_prior(li, L)
            self._check_mixture(li, L)
            if not (isinstance(L.start_step, (int, np.integer)) and L.start_step >= 0) or \
                    (L.start_step and L.mixture is not None):
                raise TopologyError(f"topology: layer '{L.name}': start_step must be an int >= 0 on a learning layer, "
                                    f"got {L.start_step!r}")
        self.names = [g.name for g in self.gvfs]

    # -- construction -----------------------------------------------------------------------------------------
    def _layer_learner(self, L: LayerDef) -> LearnerDef:
        lr = copy.copy(self.learner)
        lr.trace = L.trace or lr.trace
        lr.lam = lr.lam if L.lam is None else L.lam
        lr.alpha = lr.alpha if L.alpha is None else L.alpha
        lr.form = L.form or lr.form
        return lr

    def _signal_range(self, li: int, L: LayerDef, name: str) -> tuple:
        """The range of feature signal ``name`` of layer ``li``: a recorded signal's or an earlier layer's output's."""
        where = f"topology: layer '{L.name}'"
        if name in self._out_layer or (name in self.ranges and name in self.recorded):
            return self.ranges[name]
        if name in self._all_outputs:
            lj, ln = self._all_outputs[name]
            raise TopologyError(f"{where} uses '{name}', an output of layer '{ln}', which is "
                                f"{'this layer' if lj == li else 'a later layer'}: a layer may use only outputs "
                                "of earlier layers (no recurrence, no cycles)")
        if name in self.recorded:
            raise TopologyError(f"{where}: recorded signal '{name}' has no range; give low and high")
        raise TopologyError(f"{where}: unknown signal '{name}' (recorded signals: {self.recorded}; "
                            f"outputs of earlier layers: {sorted(self._out_layer)})")

    def _build_features(self, li: int, L: LayerDef, fd: dict) -> FeatureSpec:
        """The layer's feature spec: its signals tile coded singly and in pairs, with history (Sec. IV)."""
        where = f"topology: layer '{L.name}'"
        sigs = []
        for fs in L.features.signals:
            lo, hi = self._signal_range(li, L, fs.name)
            lo = lo if fs.low is None else float(fs.low)
            hi = hi if fs.high is None else float(fs.high)
            try:
                sigs.append(SignalRange(fs.name, lo, hi, int(_given(fs.tiles, L.features.tiles, fd["tiles"])),
                                        fs.single))
            except ValueError as e:
                raise TopologyError(f"{where}: {e}") from None
        history = fd["history"] if L.features.history is None else L.features.history
        try:
            return FeatureSpec(sigs, "all" if L.features.all_pairs else [list(p) for p in L.features.pairs],
                               tilings=int(_given(L.features.tilings, fd["tilings"])), history=int(history),
                               pair_tiles=_given(L.features.pair_tiles, fd["pair_tiles"]))
        except ValueError as e:
            raise TopologyError(f"{where}: {e}") from None

    @staticmethod
    def _group_gammas(g: GroupDef, gw: str) -> tuple[list, list]:
        """(timescales in steps, gammas) of a group, validated: n = 1 / (1 - gamma) >= 1, gamma in [0, 1)."""
        if g.gammas is not None and g.timescales:
            raise TopologyError(f"{gw}: give timescales (steps) or gammas, not both")
        if g.gammas is not None:
            gammas = [float(x) for x in g.gammas]
            if any(not 0 <= x < 1 for x in gammas):
                raise TopologyError(f"{gw}: every gamma must lie in [0, 1), got {gammas}")
            steps = [1.0 / (1.0 - x) for x in gammas]
        else:
            steps = [float(x) for x in g.timescales]
            bad = [x for x in steps if not (x >= 1 and 1.0 - 1.0 / x < 1.0)]
            if bad and bad[0] < 1:
                raise TopologyError(f"{gw}: timescale {bad[0]:g} steps is < 1 step (n = 1/(1-gamma) >= 1)")
            if bad:
                raise TopologyError(f"{gw}: timescale {bad[0]:g} steps: gamma = 1 - 1/n is not < 1 (expected "
                                    f"a finite timescale >= 1 step)")
            gammas = list(gamma_from_steps(steps)) if steps else []
        if not steps:
            raise TopologyError(f"{gw} is empty: no timescales")
        return steps, gammas

    def _build_gvfs(self, li: int, L: LayerDef) -> list:
        """The layer's GVFs, one per (group, timescale); returns their indices.  Registers each output's range: the
        target's range, times 1 / (1 - gamma) for a cumulative GVF."""
        lr = self.layer_learners[li]
        members = []
        for g in L.groups:
            gw = f"topology: layer '{L.name}' group '{g.name}'"
            steps, gammas = self._group_gammas(g, gw)
            if g.target in self.recorded:
                if g.target not in self.ranges:
                    raise TopologyError(f"{gw}: target '{g.target}' has no range")
            elif g.target in self._all_outputs and g.target not in self._out_layer:
                raise TopologyError(f"{gw}: target '{g.target}' is an output of this or a later layer")
            elif g.target not in self._out_layer:
                raise TopologyError(f"{gw}: unknown target signal '{g.target}' (recorded signals: {self.recorded})")
            lo, hi = self.ranges[g.target]
            for s, gm in zip(steps, gammas):
                name = gvf_name(g.name, s)
                if any(x.name == name for x in self.gvfs):
                    raise TopologyError(f"{gw}: GVF name '{name}' is used twice")
                members.append(len(self.gvfs))
                self.gvfs.append(_GVF(name, li, g.target, float(gm), lr.form, g.rho))
                self._out_layer[name] = li
                k = 1.0 / (1.0 - gm)
                self.ranges[name] = (min(lo * k, lo), max(hi * k, hi)) if lr.form == "cumulative" else (lo, hi)
        return members

    def _check_policies(self, li: int, L: LayerDef) -> None:
        """Off-policy groups: their rho column is recorded; a layer that learns them is GTD(lambda); a mixture of them
        importance-samples its targets by rho (``gvf.mixture``)."""
        off = [g for g in L.groups if g.rho is not None]
        if not off:
            return
        for g in off:
            gw = f"topology: layer '{L.name}' group '{g.name}'"
            if not isinstance(g.rho, str) or not g.rho:
                raise TopologyError(f"{gw}: rho must name a recorded column of importance-sampling ratios, got {g.rho!r}")
            if g.rho not in self.recorded and self.reads_rho(li):  # a frozen layer only predicts
                raise TopologyError(f"{gw}: its rho column '{g.rho}' is not a recorded signal (recorded signals: "
                                    f"{self.recorded})")
        g = off[0]
        if L.mixture is not None:
            return  # Hedge takes rho_t; it learns no weights of features, so no learner to check
        lr = self.layer_learners[li]
        if lr.algorithm != "gtd" and np.any(np.asarray(lr.alpha, dtype=float) != 0):
            raise TopologyError(f"topology: layer '{L.name}' group '{g.name}' asks an off-policy question (rho column "
                                f"'{g.rho}') but the layer learns with learner.algorithm={lr.algorithm!r}, which is "
                                f"on-policy TD(lambda): it would learn about the behaviour, not the target policy (and "
                                f"may diverge); use learner=gtd (learner.algorithm=gtd)")

    def off_policy(self, li: int) -> bool:
        """Whether layer ``li`` has an off-policy group (a rho column)."""
        return any(g.rho is not None for g in self.layers[li].groups)

    def _check_prior(self, li: int, L: LayerDef) -> None:
        if not L.prior:
            return
        where = f"topology: layer '{L.name}' prior"
        if len(L.prior) != len(self.layer_gvfs[li]):
            raise TopologyError(f"{where}: {len(L.prior)} signals for {len(self.layer_gvfs[li])} GVFs (one each)")
        for name in L.prior:
            if self._out_layer.get(name, li) >= li:
                raise TopologyError(f"{where}: '{name}' is not an output of an earlier layer")

    def _check_mixture(self, li: int, L: LayerDef) -> None:
        M = L.mixture
        if M is None:
            return
        where = f"topology: mixture layer '{L.name}'"
        if L.prior:
            raise TopologyError(f"{where}: a mixture layer takes no prior")
        n = len(self.layer_gvfs[li])
        if not M.members or any(len(m) != n for m in M.members):
            raise TopologyError(f"{where}: members must list, per member, one earlier output per GVF of the layer "
                                f"({n}), got {[len(m) for m in M.members]}")
        for m in M.members:
            for name in m:
                if self._out_layer.get(name, li) >= li:
                    raise TopologyError(f"{where}: member output '{name}' is not an output of an earlier layer")
        if M.pool not in ("all", "group", "gvf"):
            raise TopologyError(f"{where}: pool must be 'all', 'group' or 'gvf', got '{M.pool}'")
        if M.control_variate not in CONTROL_VARIATES:
            raise TopologyError(f"{where}: control_variate must be null, 'member' or 'combination', got "
                                f"{M.control_variate!r}")
        if M.prior is not None and len(M.prior) != len(M.members):
            raise TopologyError(f"{where}: {len(M.prior)} prior weights for {len(M.members)} members")
        if M.awake_from is not None:
            af = list(M.awake_from)
            if len(af) != len(M.members) or not all(isinstance(a, (int, np.integer)) and a >= 0 for a in af) \
                    or min(af) != 0:
                raise TopologyError(f"{where}: awake_from must give, per member ({len(M.members)}), the first step "
                                    f"(an int >= 0) at which it takes part, one of them 0; got {M.awake_from!r}")

    def layer_is_mixture(self, li: int) -> bool:
        return self.layers[li].mixture is not None

    # ------------------------------------------------------------------------------------------------------------
    def describe(self) -> list:
        out = []
        for i, L in enumerate(self.layers):
            d = {"layer": L.name, "gvfs": [self.gvfs[j].name for j in self.layer_gvfs[i]]}
            if L.mixture is not None:
                d["mixture"] = {"members": [list(m) for m in L.mixture.members], "pool": L.mixture.pool,
                                "eta": L.mixture.eta, "prior": L.mixture.prior, "horizon": L.mixture.horizon,
                                "half_life": L.mixture.half_life}
                if L.mixture.control_variate is not None:  # only then: earlier descriptions stay as they were
                    d["mixture"]["control_variate"] = L.mixture.control_variate
                if L.mixture.awake_from is not None:  # likewise
                    d["mixture"]["awake_from"] = [int(a) for a in L.mixture.awake_from]
            else:
                d["features"] = self.specs[i].describe()
                if L.start_step:  # only then: the descriptions of layers that learn from the start stay as they were
                    d["start_step"] = int(L.start_step)
            if self.off_policy(i):  # only then: the descriptions (cache keys) of on-policy layers stay as they were
                d["rho"] = [self.gvfs[j].rho for j in self.layer_gvfs[i]]
            out.append(d)
        return out

    def _build_mixture(self, li: int):

        L, members = self.layers[li], self.layer_gvfs[li]
        M = L.mixture
        groups = {}
        pools = [0 if M.pool == "all" else groups.setdefault(self._group_of(j), len(groups)) if M.pool == "group"
                 else k for k, j in enumerate(members)]
        width = np.array([self.ranges[self.gvfs[j].name][1] - self.ranges[self.gvfs[j].name][0] for j in members])
        return Hedge(len(M.members), [self.gvfs[j].gamma for j in members], form=self.gvfs[members[0]].form,
                     pools=pools, eta=M.eta, prior=M.prior, horizon=_horizon(M.horizon),
                     half_life=M.half_life, scale=np.maximum(width, 1e-12) ** 2,
                     control_variate=M.control_variate)

    def _group_of(self, j: int) -> str:
        """The group (target) of GVF j: GVFs of one group share a target signal."""
        return self.gvfs[j].target

    def build_hordes(self) -> list:
        """One learner per layer (a Horde, the adaptive-step learner of ``learner.step_size``, or GTD(lambda) with
        ``learner.algorithm=gtd``), zero weights."""
        out = []
        for li, members in enumerate(self.layer_gvfs):
            if self.layer_is_mixture(li):
                out.append(self._build_mixture(li))
                continue
            lr = self.layer_learners[li]
            out.append(make_learner(self.specs[li].n_features, np.array([self.gvfs[j].gamma for j in members]),
                                    lam=lr.lam, alpha=lr.alpha, trace=lr.trace, form=lr.form, dtype=np.dtype(lr.dtype),
                                    names=[self.gvfs[j].name for j in members], step_size=lr.step_size,
                                    meta_rate=lr.meta_rate, tau=lr.tau, algorithm=lr.algorithm, beta=lr.beta,
                                    policies=[self.gvfs[j].rho or "behaviour" for j in members]
                                    if lr.algorithm == "gtd" else None))
        return out

    def check_table(self, table: Mapping[str, np.ndarray]) -> int:
        """Check that every recorded signal used exists and is finite; return the number of steps."""
        T = None
        for n in self.used_signals():
            if n not in table:
                raise TopologyError(f"topology: signal '{n}' is not in the signal table (has {sorted(table)})")
            try:
                c = np.asarray(table[n], dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise TopologyError(f"topology: signal '{n}' is not numeric ({e})") from None
            bad = np.flatnonzero(~np.isfinite(c))
            if bad.size:
                raise ValueError(f"signal '{n}' is not finite (NaN or inf) at index {int(bad[0])} "
                                 f"({bad.size} steps in all); clean the log before learning")
            if T is not None and c.size != T:
                raise TopologyError(f"topology: signal '{n}' has {c.size} steps, others {T}")
            T = c.size
        if T is None or T < 2:
            raise TopologyError("topology: the signal table needs at least 2 steps")
        return T

    def used_signals(self) -> list:
        """The recorded signals the topology reads (features and targets), sorted."""
        used = {fs.name for L in self.layers if L.mixture is None for fs in L.features.signals if fs.name in self.recorded}
        used |= {g.target for g in self.gvfs if g.target in self.recorded}
        used |= {g.rho for li, L in enumerate(self.layers) if self.reads_rho(li) for g in L.groups
                 if g.rho is not None}
        return sorted(used)

    def reads_rho(self, li: int) -> bool:
        """Layer ``li`` reads its groups' rho columns: it learns off-policy, or it is a mixture of off-policy GVFs."""
        return self._learns_off_policy(li) or (self.layers[li].mixture is not None and self.off_policy(li))

    def _learns_off_policy(self, li: int) -> bool:
        """Layer ``li`` learns (not a mixture, alpha not all 0) and has off-policy groups: it reads rho."""
        L = self.layers[li]
        return L.mixture is None and self.off_policy(li) and bool(
            np.any(np.asarray(self.layer_learners[li].alpha, dtype=float) != 0))

    def online(self, hordes: Optional[list] = None) -> "OnlineRun":
        """Learn one sample at a time (e.g. live from a robot): ``run = topology.online(); y_t = run.step(values)``."""
        return OnlineRun(self, hordes if hordes is not None else self.build_hordes())

    def run(self, table: Mapping[str, np.ndarray], progress: bool = False, hordes: Optional[list] = None,
            callback: Optional[Callable[[int], None]] = None, every: int = 10000) -> TopologyResult:
        """Learn every layer online over the table; return the predictions y_t = theta_t^T phi_t of every GVF at
        every step t = 0 .. T-1 (y_0 from the initial weights: pre-trained layers predict from the first step).

        The same loop as :meth:`online` fed the table row by row; layers that read only recorded signals are encoded
        in chunks ahead of the loop instead of sample by sample (the same rows).

        ``callback``, if given, is called as ``callback(t)`` at every step ``t`` of the learning loop with
        ``t % every == 0`` (``t = 0, every, 2 every, ...``; ``t`` counts transitions ``t -> t + 1``, ``0 <= t < T - 1``),
        before that step's update: e.g. to sample time and memory along a long run.  Unused (``None``), it costs nothing.
        """
        T = self.check_table(table)
        if callback is not None and int(every) < 1:
            raise ValueError(f"Topology.run: every must be >= 1, got {every}")
        hordes = hordes if hordes is not None else self.build_hordes()
        columns = {n: np.asarray(table[n], dtype=np.float64) for n in self.used_signals()}
        loop = OnlineRun(self, hordes, table=columns, streams=callback is None)
        Y = np.zeros((T, len(self.gvfs)))
        it = range(T)
        if progress:
            it = tqdm(it, desc="learning", unit="step", mininterval=0.5, leave=False)
        every = int(every)
        for t in it:
            if callback is not None and t >= 1 and (t - 1) % every == 0:
                callback(t - 1)
            Y[t] = loop.step(None)
        clipped = {f"{self.layers[li].name}/{k}": v for li, s in enumerate(self.specs) if s is not None
                   for k, v in s.clip_counts.items()}
        return TopologyResult(names=list(self.names), predictions=Y, hordes=hordes, specs=self.specs, clipped=clipped,
                              mixture_weights=loop.mixture_weights())


class OnlineRun:
    """A topology learning one sample at a time: the loop of :meth:`Topology.run`, also used live on a robot.

    ``step(values)`` takes the recorded signals of step t (a mapping name -> value) and returns y_t (all GVFs, in
    ``topology.names`` order).  The first call encodes phi_0 and predicts y_0 = theta_0^T phi_0; every later call
    first learns on the transition t-1 -> t of each layer, in layer order (Eqs. 1-4 on phi_{t-1}, phi_t and c_t, where
    c_t is a recorded signal or an earlier layer's y_t), then predicts y_t = theta_t^T phi_t; a layer reads the y_t of
    the layers before it.  Layers with alpha = 0 (frozen advisers) only predict.

    ``table`` (used by :meth:`Topology.run`): the whole log as arrays; then ``values`` is ignored and layers fed only
    by recorded signals read rows encoded ahead in chunks.  With ``streams`` too, such a layer whose cumulants are
    recorded and whose learner is an on-policy :class:`gvf.learners.Horde` without a prior learns (or, frozen,
    predicts) a whole chunk in one call (:meth:`gvf.learners.Horde.learn_stream`: the same steps in a numba kernel)
    when the loop reaches it, and the loop reads its y_t from there: nothing that layer computes depends on a later
    layer, so the order of its updates is unchanged.
    """

    def __init__(self, topology: Topology, hordes: list, table: Optional[Mapping[str, np.ndarray]] = None,
                 streams: bool = False):
        self.topology = topo = topology
        if len(hordes) != len(topo.layers):
            raise TopologyError(f"topology: {len(hordes)} learners for {len(topo.layers)} layers")
        self.hordes = hordes
        self.t = -1
        col = {name: i for i, name in enumerate(topo.names)}
        self._mixing = [topo.layer_is_mixture(li) for li in range(len(topo.layers))]
        self._frozen = [not mix and bool(np.all(h.alpha == 0)) for mix, h in zip(self._mixing, hordes)]
        self._members = [np.asarray(m, dtype=np.intp) for m in topo.layer_gvfs]
        # mixture layers: the indices (n_members, n_gvf) of the member outputs of each of their GVFs
        self._mix_idx = [np.array([[col[nm] for nm in m] for m in L.mixture.members], dtype=np.intp)
                         if L.mixture is not None else None for L in topo.layers]
        self._mix_log = [([], []) if L.mixture is not None else None for L in topo.layers]
        self._mix_every = [max(1, int(L.mixture.record_every)) if L.mixture is not None else None for L in topo.layers]
        self._awake_from = [np.asarray(L.mixture.awake_from, dtype=np.int64)
                            if L.mixture is not None and L.mixture.awake_from is not None else None
                            for L in topo.layers]
        self._inputs, self._cumulants, self._steppers, self._rows, self._cum_rows = [], [], [], [], []
        for li, spec in enumerate(topo.specs):
            targets = [topo.gvfs[j].target for j in topo.layer_gvfs[li]]
            self._cumulants.append([(nm in col, col.get(nm, nm)) for nm in targets])
            if spec is None:  # a mixture layer: no features
                self._inputs.append([])
                self._rows.append(None)
                self._steppers.append(None)
                recorded_targets = table is not None and not any(nm in col for nm in targets)
                self._cum_rows.append(np.stack([table[nm] for nm in targets], axis=1) if recorded_targets else None)
                continue
            feeds_on_gvfs = any(nm in col for nm in spec.inputs)
            self._inputs.append([(nm in col, col.get(nm, nm)) for nm in spec.inputs])
            offline = table is not None and not feeds_on_gvfs
            self._rows.append(_OfflineRows(spec, table) if offline else None)
            self._steppers.append(None if offline else spec.stepper())
            recorded_targets = table is not None and not any(nm in col for nm in targets)
            self._cum_rows.append(np.stack([table[nm] for nm in targets], axis=1) if recorded_targets else None)
        # layers that read rho (off-policy learners, mixtures of off-policy GVFs): per GVF its rho column (None:
        # on-policy, rho = 1); with a table, the rows
        self._rho_cols = [[topo.gvfs[j].rho for j in topo.layer_gvfs[li]] if topo.reads_rho(li) else None
                          for li in range(len(topo.layers))]
        self._rho_rows = [None if cols is None or table is None else
                          np.stack([np.asarray(table[n], dtype=np.float64) if n is not None else
                                    np.ones(len(next(iter(table.values())))) for n in cols], axis=1)
                          for cols in self._rho_cols]
        self._table = table
        # layers learned a chunk at a time (see the class docstring); _chunk[li] = (first step, end, Y of the chunk)
        self._stream = [streams and type(h) is Horde and self._rows[li] is not None and self._cum_rows[li] is not None
                        and self._rho_cols[li] is None and not topo.layers[li].prior
                        and not topo.layers[li].start_step
                        for li, h in enumerate(hordes)]
        self._start = [int(L.start_step) for L in topo.layers]
        self._chunk = [None] * len(topo.layers)
        self._x = [None] * len(topo.layers)
        self.y = np.zeros(len(topo.names))
        # priors (LayerDef.prior): indices of the prior outputs, their weights w, traces e_w and last values a_{t-1}
        self._prior = []
        for li, L in enumerate(topo.layers):
            if not L.prior:
                self._prior.append(None)
                continue
            members = topo.layer_gvfs[li]
            g = np.array([topo.gvfs[j].gamma for j in members])
            beta = np.ones_like(g) if topo.gvfs[members[0]].form == "cumulative" else 1.0 - g
            h = hordes[li]
            learns = np.array([topo.gvfs[j].rho is None for j in members])  # off-policy: w held at prior_weight
            self._prior.append({"idx": np.array([col[n] for n in L.prior], dtype=np.intp), "gamma": g, "beta": beta,
                                "rho": g * np.asarray(h.lam, dtype=float), "alpha": np.asarray(h.alpha, dtype=float),
                                "w": np.full(len(members), float(L.prior_weight)), "e": np.zeros(len(members)),
                                "a": np.zeros(len(members)), "learns": None if learns.all() else learns})

    def _value(self, values, name):
        if self._table is not None:
            return self._table[name][self.t]
        try:
            return values[name]
        except KeyError:
            raise TopologyError(f"topology: step {self.t}: the sample lacks signal '{name}' (needs "
                                f"{self.topology.used_signals()})") from None

    def _prior_update(self, pr: dict, h, x, c, a_t, li: int, rho=None) -> None:
        r"""One TD(lambda) step of V_t = w a_t + theta^T phi_t on the transition t-1 -> t (a linear learner over the
        features [phi, a] whose weight on the real-valued prior starts at ``prior_weight``).  The TD error of V is
        delta = beta c_t + gamma V(t) - V(t-1) (Eqs. 1-2); with w held at w_{t-1} it is the TD error of
        theta^T phi with the cumulant c' = c_t + (gamma w a_t - w a_{t-1}) / beta, so the layer's learner updates
        theta exactly (its own traces, Eqs. 3-4) and returns delta; then the prior's weight, with its own
        accumulating trace and the step size alpha / max(1, ||phi_{t-1}||_0) of one more feature:
        e_w = gamma lambda e_w + alpha_t a_{t-1},  w += delta e_w.

        Off-policy GVFs (``rho`` given, GTD(lambda)): w stays at ``prior_weight``.  With w fixed, theta^T phi learns the
        residual v_pi - w a, whose cumulant is c' above: GTD(lambda) on c' and rho_t is exact GTD(lambda) for V.  A
        learned w would make a one of the features of GTD's gradient correction, -gamma (1 - lambda) (e^T u) x_{t+1}
        and u's (u^T x_t) x_t with u the secondary weights over [phi, a]: terms the layer's GTDHorde cannot take from
        outside, so updating w by the TD rule above next to GTD's theta would be neither algorithm."""
        w, a_prev = pr["w"], pr["a"]
        c_prior = c + (pr["gamma"] * w * a_t - w * a_prev) / pr["beta"]
        delta = h.update(self._x[li], x, c_prior) if rho is None else h.update(self._x[li], x, c_prior, rho)
        pr["e"] = pr["rho"] * pr["e"] + pr["alpha"] / max(1, len(self._x[li])) * a_prev
        pr["w"] = w + delta * pr["e"] if pr["learns"] is None else np.where(pr["learns"], w + delta * pr["e"], w)

    def step(self, values: Optional[Mapping[str, float]]) -> np.ndarray:
        self.t += 1
        y = np.zeros(len(self.y))
        for li, h in enumerate(self.hordes):
            if self._mixing[li]:
                c = self._cumulant(li, values, y) if self.t > 0 else None
                rho = self._rho(li, values) if self.t > 0 else None  # off-policy: rho_t of t-1 -> t, per GVF
                af = self._awake_from[li]
                y[self._members[li]] = h.step(y[self._mix_idx[li]], c, rho,  # Hedge: yhat_t from the members' y_t
                                              None if af is None else self.t >= af)
                if self.t % self._mix_every[li] == 0:
                    self._mix_log[li][0].append(self.t)
                    self._mix_log[li][1].append(h.weights.copy())
                continue
            if self._stream[li]:
                x = self._rows[li][self.t]
                ch = self._chunk[li]
                if ch is None or not ch[0] <= self.t < ch[1]:
                    rows = self._rows[li]  # its chunk holding step t is encoded: steps rows.a .. rows.b - 1
                    R = rows.rows[self.t - rows.a:]
                    Y = h.predict_rows(R) if self._frozen[li] else h.learn_stream(
                        R, self._cum_rows[li][self.t:rows.b], prev=self._x[li] if self.t > 0 else None)
                    ch = self._chunk[li] = (self.t, rows.b, Y)
                y[self._members[li]] = ch[2][self.t - ch[0]]
                self._x[li] = x
                continue
            if self._rows[li] is not None:
                x = self._rows[li][self.t]
            else:
                x = self._steppers[li].step(np.array([y[k] if is_gvf else self._value(values, k)
                                                      for is_gvf, k in self._inputs[li]], dtype=np.float64))
            pr = self._prior[li]
            if self.t > self._start[li] and not self._frozen[li]:  # a late learner: from start_step on
                c = self._cumulant(li, values, y)
                rho = self._rho(li, values)  # rho_t of the transition t-1 -> t (row t's action), per GVF
                if pr is not None:
                    self._prior_update(pr, h, x, c, y[pr["idx"]], li, rho)
                elif rho is None:
                    h.update(self._x[li], x, c)  # theta_{t-1} -> theta_t on phi_{t-1}, phi_t, c_t
                else:
                    h.update(self._x[li], x, c, rho)  # GTD(lambda) with importance sampling
            y[self._members[li]] = h.predict(x)  # y_t = theta_t^T phi_t
            if pr is not None:
                a_t = y[pr["idx"]]
                y[self._members[li]] += pr["w"] * a_t  # y_t = w_t a_t + theta_t^T phi_t
                pr["a"] = a_t
            self._x[li] = x
        self.y = y
        return y

    # ----------------------------------------------------------------- changes while the stream plays (live)
    def _layer(self, name: str) -> int:
        for li, L in enumerate(self.topology.layers):
            if L.name == name:
                return li
        raise TopologyError(f"topology: no layer '{name}' (layers: {[L.name for L in self.topology.layers]})")

    def _future(self, step: int, what: str) -> int:
        step = int(step)
        if step <= self.t:
            raise TopologyError(f"topology: {what} from step {step}: steps up to {self.t} have run (only a later "
                                f"step can be changed: the run stays causal and equal to one built with it)")
        return step

    def wake(self, layer: str, member: int, step: int) -> None:
        """Member ``member`` of the mixture ``layer`` takes part from ``step`` on (``MixtureDef.awake_from``: a member
        that joins late), ``step`` later than every step run so far: the run is then exactly the run of a topology
        built with that ``awake_from``, since a member asleep until ``step`` was asleep in both."""
        li = self._layer(layer)
        af = self._awake_from[li]
        if af is None:
            raise TopologyError(f"topology: layer '{layer}' is not a mixture with awake_from (MixtureDef.awake_from)")
        if not 0 <= int(member) < len(af):
            raise TopologyError(f"topology: layer '{layer}' has {len(af)} members, not member {member}")
        if af[member] <= self.t:
            raise TopologyError(f"topology: layer '{layer}' member {member} is awake since step {af[member]}")
        af[member] = self._future(step, f"waking member {member} of '{layer}'")

    def start(self, layer: str, step: int) -> None:
        """The learning ``layer`` learns from ``step`` on (``LayerDef.start_step``: a learner that begins late; its
        first update on the transition step -> step + 1), ``step`` later than every step run so far and the layer
        not learning yet: then exactly the run of a topology built with that ``start_step``."""
        li = self._layer(layer)
        if self._mixing[li] or self._frozen[li]:
            raise TopologyError(f"topology: layer '{layer}' does not learn (a mixture or frozen)")
        if self._start[li] < self.t:
            raise TopologyError(f"topology: layer '{layer}' learns since step {self._start[li]}")
        self._start[li] = self._future(step, f"starting layer '{layer}'")

    def set_weights(self, layer: str, rows, weights: np.ndarray) -> None:
        """The weights of GVFs ``rows`` (indices within ``layer``) of a frozen layer (alpha = 0: what it predicts
        from the next step on), e.g. an adviser trained while the stream plays for a member asleep until now."""
        li = self._layer(layer)
        if not self._frozen[li]:
            raise TopologyError(f"topology: layer '{layer}' learns: its weights are its own (set_weights is for a "
                                f"frozen layer)")
        h = self.hordes[li]
        rows = np.asarray(rows, dtype=np.intp)
        W = np.asarray(weights, dtype=np.float64)
        if W.shape != (len(rows), h.n_features):
            raise TopologyError(f"topology: layer '{layer}': weights of shape {W.shape} for {len(rows)} GVFs of "
                                f"{h.n_features} features")
        theta = h.weights  # a fresh array (the learner keeps its weights per group)
        theta[rows] = W
        h.weights = theta

    def _cumulant(self, li: int, values, y: np.ndarray) -> np.ndarray:
        """c_t of layer ``li``'s GVFs: the recorded row, or per GVF its target's value (an earlier layer's output in
        ``y`` or a sample's signal)."""
        if self._cum_rows[li] is not None:
            return self._cum_rows[li][self.t]
        return np.array([y[k] if is_gvf else self._value(values, k) for is_gvf, k in self._cumulants[li]],
                        dtype=np.float64)

    def _rho(self, li: int, values) -> Optional[np.ndarray]:
        """rho_t per GVF of an off-policy layer (1 for its on-policy GVFs); None for an on-policy layer."""
        cols = self._rho_cols[li]
        if cols is None:
            return None
        if self._rho_rows[li] is not None:
            return self._rho_rows[li][self.t]
        return np.array([1.0 if n is None else self._value(values, n) for n in cols], dtype=np.float64)

    def mixture_weights(self) -> dict:
        """Per mixture layer: (steps, weights (n_records, n_members, n_pools)), recorded every ``record_every`` steps."""
        return {self.topology.layers[li].name: (np.asarray(lg[0]), np.asarray(lg[1]))
                for li, lg in enumerate(self._mix_log) if lg is not None}
