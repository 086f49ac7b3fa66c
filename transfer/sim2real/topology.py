"""The arm's topology on the real stream (Fig. 6): the frozen advisers (alpha = 0) whose outputs are features, then the
real GVFs over their own features (+ the tile-coded adviser outputs; warm-started from the adviser; with the adviser's
prediction as a prior), as the arm (``transfer.arms``) says."""
from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Sequence

from ..topology import FeatureSignal, LayerDef, Topology, gvf_name
from .inputs import TransferInputs
from .questions import question_groups

__all__ = ["ArmTopology", "arm_topology"]


@dataclass
class ArmTopology:
    topology: Topology
    hordes: list  # one learner per layer, weights set (frozen advisers, warm start)
    real_names: list  # the real GVFs (the last layer), the ones scored

    def __iter__(self):  # topo, hordes, real_names = arm_topology(...)
        return iter((self.topology, self.hordes, self.real_names))


def arm_topology(inputs: TransferInputs, columns: Sequence[str], ranges: dict, advisers: list) -> ArmTopology:
    """Layers for a real log with the learning-table ``columns`` and their ``ranges``; the learners, weights set."""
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
