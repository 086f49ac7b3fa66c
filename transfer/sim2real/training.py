"""An adviser: the questions learned on simulated sessions (one stream per session) with the advisers' own learner,
then frozen, saved, logged and registered (``gvf.advisers``).  Cached by what it learned from and how."""
from __future__ import annotations

import logging
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Optional

from gvf.advisers import Adviser
from gvf.topology import LayerDef, Topology
from irobot.provenance import code_version, git_commit
from transfer.infra.locks import locked
from transfer.infra.tracking import flatten
from transfer.sim2real.adviser_store import log_adviser
from transfer.sim2real.inputs import AdviserPlan, TransferInputs
from transfer.sim2real.questions import question_groups, question_table
from transfer.sim2real.simcache import sim_key

log = logging.getLogger(__name__)

__all__ = ["adviser_topology", "train_adviser", "cached_adviser"]


def adviser_topology(inputs: TransferInputs, plan: AdviserPlan, learn_tables: list, ranges: dict) -> Topology:
    """One layer: a GVF group per question (``adv_<question>``) over the real GVFs' own features, the advisers' learner."""
    layer = LayerDef("adviser", inputs.features, question_groups(inputs.questions, "adv_"))
    return Topology([layer], recorded=list(learn_tables[0]), signal_ranges=ranges, learner=plan.learner,
                    feature_defaults=inputs.feature_defaults)


def train_adviser(inputs: TransferInputs, plan: AdviserPlan, sim_tables: list, member: int, tracker,
                  run_name: str, tags: Optional[dict] = None) -> Adviser:
    """Learn the questions on ``sim_tables`` (``[(table, key)]``: simulated sessions by their sim key, recorded logs by
    ``log:<sha256>``), one stream each, in order; freeze, save, log and register.  Cached under
    ``plan.cache_dir/advisers/<key>``, the key hashing the layer, the learner, the sessions, the member and the code
    version; parallel jobs needing the same adviser: one trains it, the others wait and load it."""
    if plan.learner.form != inputs.learner.form:
        raise ValueError(f"adviser.learner.form '{plan.learner.form}' differs from learner.form "
                         f"'{inputs.learner.form}': the advisers must answer the real GVFs' questions in the same form")
    learn_tables, ranges = [], None
    for i, (tab, key) in enumerate(sim_tables):
        table, ranges = question_table(tab, inputs.questions, inputs.features,
                                       f"adviser stream {i} ({key})" if str(key).startswith("log:") else
                                       f"simulated session {i}")
        learn_tables.append(table)
    topo = adviser_topology(inputs, plan, learn_tables, ranges)

    return cached_adviser(plan, {"layer": topo.describe(), "learner": asdict(plan.learner),
                                 "sims": [k for _, k in sim_tables], "member": member},
                          lambda folder, akey: _train_and_log(inputs, plan, topo, learn_tables, folder, akey, member,
                                                              tracker, run_name, tags))


def cached_adviser(plan: AdviserPlan, made_from: dict, make: Callable[[Path, str], Adviser]) -> Adviser:
    """The adviser cached under ``plan.cache_dir/advisers/<key>``, the key hashing ``made_from`` and the code
    version; else ``make(folder, key)`` makes it (and saves it there).  Parallel jobs needing the same adviser: one
    makes it, the others wait and load it."""
    akey = sim_key({**made_from, "code": code_version()})
    folder = Path(plan.cache_dir) / "advisers" / akey
    with locked(folder):
        if (folder / "adviser.json").exists():
            log.info("adviser %s from the cache (%s)", akey, folder)
            return Adviser.load(folder)
        return make(folder, akey)


def _train_and_log(inputs, plan, topo, learn_tables, folder, akey, member, tracker, run_name, tags) -> Adviser:

    with tracker.run(f"{run_name}-{akey}", {**(tags or {}), "stage": "adviser", "adviser_key": akey},
                     batch=True) as run:
        run.log_params(flatten({"adviser": {"learner": asdict(plan.learner)}}))
        hordes = topo.build_hordes()
        for table in learn_tables:
            for h in hordes:
                h.reset_traces()
            res = topo.run(table, progress=plan.progress, hordes=hordes)
        adv = Adviser.from_horde(hordes[0], topo.specs[0], [g.target for g in topo.gvfs],
                                 meta={"setting": inputs.setting, "member": member, "adviser_key": akey,
                                       "questions": [q.name for q in inputs.questions], "git_commit": git_commit(),
                                       "sim_sessions": len(learn_tables)})
        uris = log_adviser(run, adv, folder, registered_name=plan.register_name)
        run.set_tags(uris)
        run.log_metrics({"adviser/steps": float(sum(len(t[next(iter(t))]) for t in learn_tables)),
                         "adviser/clipped": float(sum(res.clipped.values()))})
    return adv
