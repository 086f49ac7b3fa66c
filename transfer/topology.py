"""Multilayer GVF topologies (Sherstan & Pilarski, Fig. 2).

A topology is an ordered list of layers.  A layer is one Horde: one feature vector shared by its groups, and each
group is one target signal at one or more timescales.  A layer's features may code recorded signals and the outputs
of GVFs of *earlier* layers (tile coded individually and in pairs, optional history); no recurrence, as in the
paper.  All layers learn online and simultaneously: at each step the layers are updated in order, and each reads
the current outputs of the layers before it.

GVF names are ``<group>_<timescale in steps>``, e.g. ``primary_s1_2``.

Ranges for tile coding: a feature signal without explicit ``low``/``high`` takes the range of the recorded signal
(``signal_ranges``) or, for a GVF output, the range its prediction can take: the target's range times
1 / (1 - gamma) for a cumulative GVF, the target's range for an instantaneous one.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, List, Mapping, Optional, Sequence

import numpy as np

from .features import FeatureSpec, SignalRange
from .learners import Horde, gamma_from_steps

__all__ = ["FeatureSignal", "FeaturesDef", "GroupDef", "LayerDef", "LearnerDef", "TopologyError", "Topology",
           "TopologyResult", "gvf_name"]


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


@dataclass
class LearnerDef:
    trace: str = "accumulating"
    lam: float = 0.9
    alpha: float = 0.1
    form: str = "cumulative"
    dtype: str = "float64"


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


@dataclass
class TopologyResult:
    names: list
    predictions: np.ndarray  # (T, n_gvf): y_t = theta_t^T phi_t, the prediction made at step t
    hordes: list
    specs: list
    clipped: dict  # signal -> number of clipped inputs, per layer "layer/signal"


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
    """Validated layers, ready to run on a signal table.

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
            ranges = {k: (float(v[0]), float(v[1])) for k, v in signal_ranges.items()}
        except (TypeError, ValueError, IndexError, KeyError) as e:
            raise TopologyError(f"topology: signal_ranges must map each signal to (low, high) numbers, got "
                                f"{dict(signal_ranges)} ({e})") from None
        self.gvfs: list[_GVF] = []
        self.specs: list[FeatureSpec] = []
        self.layer_gvfs: list[list[int]] = []
        self.layer_learners: list[LearnerDef] = []
        out_layer: dict[str, int] = {}
        all_outputs = {gvf_name(g.name, s): (i, L.name) for i, L in enumerate(self.layers) for g in L.groups
                       for s in (g.timescales or [])}
        names_seen = set()
        for li, L in enumerate(self.layers):
            where = f"topology: layer '{L.name}'"
            lr = LearnerDef(trace=L.trace or learner.trace, lam=learner.lam if L.lam is None else L.lam,
                            alpha=learner.alpha if L.alpha is None else L.alpha, form=L.form or learner.form,
                            dtype=learner.dtype)
            self.layer_learners.append(lr)
            if not L.groups:
                raise TopologyError(f"{where} has no groups")
            # -- features ---------------------------------------------------------------------------------------
            sigs = []
            for fs in L.features.signals:
                if fs.name in ranges and fs.name in self.recorded:
                    lo, hi = ranges[fs.name]
                elif fs.name in out_layer:
                    lo, hi = ranges[fs.name]
                elif fs.name in all_outputs:
                    lj, ln = all_outputs[fs.name]
                    raise TopologyError(f"{where} uses '{fs.name}', an output of layer '{ln}', which is "
                                        f"{'this layer' if lj == li else 'a later layer'}: a layer may use only outputs "
                                        "of earlier layers (no recurrence, no cycles)")
                elif fs.name in self.recorded:
                    raise TopologyError(f"{where}: recorded signal '{fs.name}' has no range; give low and high")
                else:
                    raise TopologyError(f"{where}: unknown signal '{fs.name}' (recorded signals: {self.recorded}; "
                                        f"outputs of earlier layers: {sorted(out_layer)})")
                lo = lo if fs.low is None else float(fs.low)
                hi = hi if fs.high is None else float(fs.high)
                try:
                    sigs.append(SignalRange(fs.name, lo, hi, int(_given(fs.tiles, L.features.tiles, fd["tiles"])),
                                            fs.single))
                except ValueError as e:
                    raise TopologyError(f"{where}: {e}") from None
            tilings = _given(L.features.tilings, fd["tilings"])
            history = fd["history"] if L.features.history is None else L.features.history
            try:
                spec = FeatureSpec(sigs, "all" if L.features.all_pairs else [list(p) for p in L.features.pairs],
                                   tilings=int(tilings), history=int(history),
                                   pair_tiles=_given(L.features.pair_tiles, fd["pair_tiles"]))
            except ValueError as e:
                raise TopologyError(f"{where}: {e}") from None
            self.specs.append(spec)
            # -- groups -----------------------------------------------------------------------------------------
            members = []
            for g in L.groups:
                gw = f"{where} group '{g.name}'"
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
                if g.target in self.recorded:
                    if g.target not in ranges:
                        raise TopologyError(f"{gw}: target '{g.target}' has no range")
                elif g.target in out_layer:
                    pass
                elif g.target in all_outputs:
                    raise TopologyError(f"{gw}: target '{g.target}' is an output of this or a later layer")
                else:
                    raise TopologyError(f"{gw}: unknown target signal '{g.target}' (recorded signals: {self.recorded})")
                lo, hi = ranges[g.target]
                for s, gm in zip(steps, gammas):
                    name = gvf_name(g.name, s)
                    if name in names_seen:
                        raise TopologyError(f"{gw}: GVF name '{name}' is used twice")
                    names_seen.add(name)
                    k = 1.0 / (1.0 - gm) if lr.form == "cumulative" else 1.0
                    members.append(len(self.gvfs))
                    self.gvfs.append(_GVF(name, li, g.target, float(gm), lr.form))
                    out_layer[name] = li
                    ranges[name] = (min(lo * k, lo), max(hi * k, hi)) if lr.form == "cumulative" else (lo, hi)
            self.layer_gvfs.append(members)
        self.names = [g.name for g in self.gvfs]
        self.ranges = ranges

    # ------------------------------------------------------------------------------------------------------------
    def describe(self) -> list:
        return [{"layer": L.name, "features": self.specs[i].describe(),
                 "gvfs": [self.gvfs[j].name for j in self.layer_gvfs[i]]} for i, L in enumerate(self.layers)]

    def build_hordes(self) -> list:
        out = []
        for li, members in enumerate(self.layer_gvfs):
            lr = self.layer_learners[li]
            out.append(Horde(self.specs[li].n_features, np.array([self.gvfs[j].gamma for j in members]), lam=lr.lam,
                             alpha=lr.alpha, trace=lr.trace, form=lr.form, dtype=np.dtype(lr.dtype),
                             names=[self.gvfs[j].name for j in members]))
        return out

    def check_table(self, table: Mapping[str, np.ndarray]) -> int:
        """Check that every recorded signal used exists and is finite; return the number of steps."""
        used = {fs.name for L in self.layers for fs in L.features.signals if fs.name in self.recorded}
        used |= {g.target for g in self.gvfs if g.target in self.recorded}
        T = None
        for n in sorted(used):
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

    def run(self, table: Mapping[str, np.ndarray], progress: bool = False, hordes: Optional[list] = None,
            callback: Optional[Callable[[int], None]] = None, every: int = 10000) -> TopologyResult:
        """Learn every layer online over the table; return the predictions y_t of every GVF at every step.

        ``callback``, if given, is called as ``callback(t)`` at every step ``t`` of the learning loop with
        ``t % every == 0`` (``t = 0, every, 2 every, ...``; ``t`` counts transitions ``t -> t + 1``, ``0 <= t < T - 1``),
        before that step's update: e.g. to sample time and memory along a long run.  Unused (``None``), it costs nothing.
        """
        T = self.check_table(table)
        hordes = hordes if hordes is not None else self.build_hordes()
        n = len(self.gvfs)
        Y = np.zeros((T, n))
        # A layer whose features and targets are all recorded signals is encoded for the whole log at once.
        col = {name: i for i, name in enumerate(self.names)}
        offline, steppers, in_idx, cum_src = [], [], [], []
        for li, spec in enumerate(self.specs):
            members = self.layer_gvfs[li]
            online_in = any(nm in col for nm in spec.inputs)
            offline.append(None if online_in else _OfflineRows(spec, table))
            steppers.append(spec.stepper() if online_in else None)
            in_idx.append([(True, col[nm]) if nm in col else (False, np.asarray(table[nm], dtype=np.float64))
                           for nm in spec.inputs])
            cum_src.append([(True, col[self.gvfs[j].target]) if self.gvfs[j].target in col else
                            (False, np.asarray(table[self.gvfs[j].target], dtype=np.float64)) for j in members])
        recorded_cum = [np.stack([src for is_gvf, src in cs if not is_gvf], axis=1) if any(not g for g, _ in cs) else None
                        for cs in cum_src]

        def features(li, t, y_t):
            if offline[li] is not None:
                return offline[li][t]
            vals = np.array([y_t[src] if is_gvf else src[t] for is_gvf, src in in_idx[li]])
            return steppers[li].step(vals)

        def cumulant(li, t, y_t):
            if recorded_cum[li] is not None and all(not g for g, _ in cum_src[li]):
                return recorded_cum[li][t]
            return np.array([y_t[src] if is_gvf else src[t] for is_gvf, src in cum_src[li]])

        frozen = [bool(np.all(h.alpha == 0)) for h in hordes]
        x_t = [features(li, 0, Y[0]) for li in range(len(self.layers))]
        it = range(T - 1)
        if progress:
            from tqdm.auto import tqdm
            it = tqdm(it, desc="learning", unit="step", mininterval=0.5, leave=False)
        if callback is not None:  # wrap the step iterator: no per-step cost when there is no callback
            every = int(every)
            if every < 1:
                raise ValueError(f"Topology.run: every must be >= 1, got {every}")

            def _every(steps):
                for t in steps:
                    if t % every == 0:
                        callback(t)
                    yield t

            it = _every(it)
        for t in it:
            y_next = Y[t + 1]
            for li, h in enumerate(hordes):
                x_next = features(li, t + 1, y_next)
                if not frozen[li]:  # a frozen layer (alpha = 0, e.g. a sim-trained adviser) only predicts
                    h.update(x_t[li], x_next, cumulant(li, t + 1, y_next))
                y_next[self.layer_gvfs[li]] = h.predict(x_next)
                x_t[li] = x_next
        clipped = {f"{self.layers[li].name}/{k}": v for li, s in enumerate(self.specs) for k, v in s.clip_counts.items()}
        return TopologyResult(names=list(self.names), predictions=Y, hordes=hordes, specs=self.specs, clipped=clipped)
