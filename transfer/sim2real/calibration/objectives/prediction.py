"""The ``prediction`` objective: the zero-shot NRMSE on the real logs of an adviser trained in the simulation.

A simulator is good for transfer when what an adviser learns in it predicts the real robot, which signal statistics
(:mod:`.statistics`) only stand in for.  So, as in Ruiz et al. 2019 (*Learning to Simulate*: the simulator's
parameters scored by the real-data performance of a model trained in it) and Muratore et al. 2021 (*BayRn*: the
same with the real return of a policy), a simulated session is scored by the adviser it teaches:

1. the session's learning table (``transfer.sim2real.question_table``: the feature signals and one cumulant per
   question), learned by the adviser topology of the transfer experiment (``transfer.sim2real.training``'s
   ``adviser_topology``, ``Topology.run``: one GVF group per question over the experiment's features, with the
   advisers' own learner ``adviser.learner``), exactly as ``train_adviser`` learns one session;
2. the frozen adviser's predictions on each real log, ``y_t = theta^T phi_t`` (binary features: the sum of the
   active weights, as ``Adviser.predict_table``), before any learning on the real log ("zero-shot");
3. per GVF, the NRMSE over the valid steps of the whole log against the ideal prediction
   (``gvf.evaluation``: ``ideal_prediction`` ``G_t = sum_k gamma^k c_{t+k+1}`` times ``1 - gamma`` in the
   instantaneous form, ``valid_mask`` with ``eps_tail``, ``nrmse`` normalised by the std of the ideal over the valid
   steps): the ideal, mask and scale of the learning curves of ``transfer.experiments.common.evaluate``, so a
   constant prediction of the mean scores 1;
4. the log's ``total``: the mean NRMSE over the GVFs (terms ``nrmse_<timescale>``: the mean over the questions at
   each timescale).

What the real logs give (the learning tables, their active features, ideals and masks) is computed once, in
``prepare``.  ``session_s``: the simulated seconds the adviser learns from, by default the experiment's
``transfer.sim_duration_s`` (180 s for ``lightbump_transfer``), so the score is the zero-shot NRMSE of the adviser the
experiment trains.  A shorter session would be a cheaper proxy, but on the five real logs it ranks random robot
candidates differently (Spearman 0.60 for 45 s, 0.79 for 90 s against 180 s; ``python -m transfer.calibrate.study
proxy``), so it is not the default.  The session starts at the arena's robot start without the experiment's
per-seed variation (the start heading only sets the spin's phase; the wall is the scene being profiled).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from omegaconf import OmegaConf

from gvf.evaluation import ideal_prediction, nrmse, valid_mask
from gvf.learners.horde import DivergenceError
from gvf.topology import FeaturesDef, LearnerDef
from transfer.sim2real.arms import get_arm
from transfer.sim2real.calibration.objectives import Target
from transfer.sim2real.inputs import AdviserPlan, TransferInputs
from transfer.sim2real.questions import Question, question_table
from transfer.sim2real.training import adviser_topology

__all__ = ["Prediction", "zero_shot_nrmse"]

_BAD = 100.0  # a diverged adviser: a finite, bad score


@dataclass
class Prediction:
    """Settings of the ``prediction`` objective (``calibrate.objective``); the experiment's questions, features and
    advisers' learner as plain values (``transfer.questions``, ``transfer.features``, ``adviser.learner``,
    ``features`` defaults, ``evaluation.eps_tail``)."""

    name: ClassVar[str] = "prediction"
    questions: list = field(default_factory=list)  # transfer.questions entries (name, target, timescales, scale, ...)
    features: dict = field(default_factory=dict)  # transfer.features (a FeaturesDef)
    learner: dict = field(default_factory=dict)  # adviser.learner (a LearnerDef)
    feature_defaults: dict = field(default_factory=dict)  # features.* (tilings, tiles, pair_tiles, history)
    session_s: float = 180.0  # simulated seconds the adviser learns from (transfer.sim_duration_s)
    eps_tail: float = 0.01  # evaluation.eps_tail: steps whose truncated return misses more are masked

    @classmethod
    def from_node(cls, node: dict | None) -> "Prediction":
        node = dict(node or {})
        known = {"questions", "features", "learner", "feature_defaults", "session_s", "eps_tail"}
        unknown = sorted(set(node) - known)
        if unknown:
            raise ValueError(f"calibrate.objective (prediction): unknown key(s) {unknown} (known: {sorted(known)})")
        node = {k: v for k, v in node.items() if v is not None}
        obj = cls(**node)
        obj.questions = [dict(q) for q in obj.questions]
        obj.features, obj.learner = dict(obj.features), dict(obj.learner)
        obj.feature_defaults = dict(obj.feature_defaults)
        obj.session_s, obj.eps_tail = float(obj.session_s), float(obj.eps_tail)
        if not obj.questions:
            raise ValueError("calibrate.objective.questions: the prediction objective needs the experiment's questions "
                             "(transfer.questions; python -m transfer.calibrate takes them from `experiment=`)")
        if not obj.features.get("signals") and not obj.features.get("pairs"):
            raise ValueError("calibrate.objective.features: the prediction objective needs the advisers' features "
                             "(transfer.features)")
        if not obj.session_s > 0:
            raise ValueError(f"calibrate.objective.session_s: must be > 0, got {obj.session_s}")
        obj.typed()  # a bad question, feature or learner fails here, naming its key
        return obj

    # -------------------------------------------------------------------------------------------------------------
    def typed(self):
        """``(TransferInputs, AdviserPlan)`` of ``transfer.sim2real`` for these settings (what ``adviser_topology``
        takes; the arm is irrelevant to it)."""

        def typed(cls, node, key):
            try:
                return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), node))
            except Exception as exc:  # omegaconf names the key
                raise ValueError(f"calibrate.objective.{key}: {str(exc).splitlines()[0]}") from None

        learner = typed(LearnerDef, self.learner, "learner")
        inputs = TransferInputs(setting="calibrate", arm=get_arm("frozen"),
                                questions=[typed(Question, q, f"questions[{i}]") for i, q in enumerate(self.questions)],
                                features=typed(FeaturesDef, self.features, "features"), learner=learner,
                                feature_defaults=dict(self.feature_defaults))
        return inputs, AdviserPlan(n=1, learner=learner)

    def _topology(self, inputs, plan, table: dict, ranges: dict):

        return adviser_topology(inputs, plan, [table], ranges)

    def prepare(self, logs: list[dict], node: dict, fixed: dict | None = None) -> Target:
        """Each real log's learning table as the adviser sees it: its active features (the adviser's feature spec),
        and per GVF the ideal prediction and the valid mask; the session lasts ``session_s``."""

        inputs, plan = self.typed()
        per_log, spec = [], None
        for r in logs:
            table, ranges = question_table(r["table"], inputs.questions, inputs.features, r["name"])
            topo = self._topology(inputs, plan, table, ranges)
            spec = topo.specs[0].describe()
            T = len(next(iter(table.values())))
            ideal = np.stack([ideal_prediction(table[g.target], g.gamma, g.form) for g in topo.gvfs], axis=1)
            mask = np.stack([valid_mask(T, g.gamma, self.eps_tail) for g in topo.gvfs], axis=1)
            per_log.append({"active": topo.specs[0].encode_table(table).astype(np.int32), "ideal": ideal,
                            "mask": mask, "spec": spec})
        names = [g.name for g in topo.gvfs]
        steps = {g.name: int(round(1.0 / (1.0 - g.gamma))) for g in topo.gvfs}
        return Target(duration_s=float(self.session_s), settings={"gvfs": names, "session_s": float(self.session_s)},
                      per_log=per_log, context={"timescales": steps})

    def score(self, table, target: Target) -> list[dict]:
        """Train an adviser on the simulated ``table`` and score its zero-shot NRMSE on every real log of
        ``target``."""
        inputs, plan = self.typed()

        learn, ranges = question_table(table, inputs.questions, inputs.features, "simulated session")
        topo = self._topology(inputs, plan, learn, ranges)
        if topo.specs[0].describe() != target.per_log[0]["spec"]:
            raise ValueError("calibrate.objective (prediction): the simulated session's feature spec differs from the "
                             "real logs' (a feature signal without a fixed range in the log schema? give low and high)")
        hordes = topo.build_hordes()
        for h in hordes:
            h.reset_traces()

        try:
            topo.run(learn, hordes=hordes)  # train_adviser's loop for one session
        except DivergenceError as exc:  # the learner diverged on this simulation: a bad (finite) score, and say so
            return [{"total": _BAD, "error": str(exc)} for _ in target.per_log]
        weights = hordes[0].weights
        steps = target.context["timescales"]
        out = []
        for real in target.per_log:
            out.append(zero_shot_nrmse(weights, real["active"], real["ideal"], real["mask"], target.settings["gvfs"],
                                       steps))
        return out


def zero_shot_nrmse(weights: np.ndarray, active: np.ndarray, ideal: np.ndarray, mask: np.ndarray, names: list,
                    timescales: dict) -> dict:
    """The frozen adviser's NRMSE on one real log: ``weights`` (n_gvf, n_features), the log's ``active`` features
    (T, n_active), per GVF the ``ideal`` (T, n_gvf) and the ``mask`` (T, n_gvf) -> ``{"total", "nrmse_<steps>"}``."""

    Y = weights.T[active].sum(axis=1)  # y_t = theta^T phi_t for binary phi: the sum of the active weights
    vals = np.asarray([nrmse(Y[:, j], ideal[:, j], mask[:, j]) for j in range(len(names))])
    vals = np.where(np.isfinite(vals), vals, _BAD)
    out = {"total": float(np.mean(vals))}
    for s in sorted(set(timescales.values())):
        out[f"nrmse_{s}"] = float(np.mean([v for n, v in zip(names, vals) if timescales[n] == s]))
    return out
