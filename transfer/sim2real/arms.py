"""The arms of the transfer experiment, one record each: how the real GVFs use what was learned in simulation.

Every arm learns the same questions on the same real log with the same own features and learner; an arm says only

* ``feeds_outputs``: the advisers' predictions, computed online on the real stream, are tile-coded features of the
  real GVFs beside their own (the paper's Fig. 6);
* ``warm_start``: the real GVFs start from the adviser's weights (their features must be the adviser's);
* ``prior``: each real GVF adds the adviser's prediction of its question as a real-valued feature whose weight
  starts at 1 (``LayerDef.prior``): it starts where warm start starts, copying the adviser, and learns a correction on
  its own features; the weight learns too, so an adviser that is wrong on this robot can be overruled;
* ``bank``: the advisers are a bank, one per scene hypothesis (``adviser.bank``), combined online by how well each
  predicts the real stream (``gvf.mixture.Hedge``); the real GVFs take the bank's weighted prediction as their
  prior (as ``prior`` does with one adviser);
* ``scratch_member``: the real GVFs above learn beside GVFs learning from scratch, and the arm predicts their online
  combination, with most prior weight on learning from scratch (the ``safe`` arm);
* ``n_advisers``: how many advisers (``"ensemble_size"``: ``adviser.ensemble_size`` of them; ``"bank"``: one per
  hypothesis of ``adviser.bank``);
* ``sim_domain``: the simulator domain the advisers learn in: ``"sim"`` (``sim.domain``) or ``"ensemble"``
  (``ensemble_domain``, randomised per member).

An arm is plain data; ``transfer.config.transfer_inputs`` / ``adviser_plan`` resolve it against a config once.

Adding an arm is one entry in :data:`ARMS` and one file in ``conf/adviser/``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

__all__ = ["Arm", "ARMS", "BASELINE", "get_arm"]

BASELINE = "none"


@dataclass(frozen=True)
class Arm:
    name: str
    description: str
    feeds_outputs: bool = False
    warm_start: bool = False
    prior: bool = False
    bank: bool = False
    scratch_member: bool = False
    n_advisers: Union[int, str] = 0
    sim_domain: Optional[str] = None  # "sim" | "ensemble" | None (no adviser)


ARMS = {a.name: a for a in (
    Arm(BASELINE, "own features only: the from-scratch baseline"),
    Arm("frozen", "own features + the tile-coded outputs of one frozen sim-trained adviser", feeds_outputs=True,
        n_advisers=1, sim_domain="sim"),
    Arm("warm_start", "own features, weights initialised from the sim-trained GVFs", warm_start=True, n_advisers=1,
        sim_domain="sim"),
    Arm("prior", "own features + the tile-coded adviser outputs + the adviser's prediction as a prior whose weight "
        "starts at 1 (starts like warm start, can be overruled)", feeds_outputs=True, prior=True, n_advisers=1,
        sim_domain="sim"),
    Arm("ensemble", "own features + the outputs of several advisers from differently randomised simulations",
        feeds_outputs=True, n_advisers="ensemble_size", sim_domain="ensemble"),
    Arm("bank", "a bank of frozen advisers, one per scene hypothesis, weighted online by how well each predicts the "
        "real stream; the real GVFs start from the bank's weighted prediction as a prior", prior=True, bank=True,
        n_advisers="bank", sim_domain="sim"),
    Arm("safe", "the bank arm beside learning from scratch, combined online with most prior weight on learning from "
        "scratch: never much worse than from scratch, as fast as the bank when the bank is right", prior=True,
        bank=True, scratch_member=True, n_advisers="bank", sim_domain="sim"),
)}


def get_arm(name: str) -> Arm:
    try:
        return ARMS[name]
    except KeyError:
        raise ValueError(f"adviser.arm: unknown arm '{name}' (known: {sorted(ARMS)})") from None
