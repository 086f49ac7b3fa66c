"""Prediction-driven fixed responses (Pavlovian control; Modayil & Sutton 2014): a learned prediction, a threshold
and a hand-made response, in one closed loop for simulation and the robot.

==============  =====================================================================================================
``reflex``      :class:`ReflexDef` (``conf/reflex/*.yaml``: the predictions watched, the threshold, the response) and
                :class:`Reflex`, its state machine with known action probabilities mu; :class:`RandomReflex`, the same
                response at random times (``make_reflex`` makes either)
``loop``        :class:`ControlLoop`: per packet the learning row, the topology's step, the reflex or the behaviour;
                the offline replay of a closed-loop log (same predictions, same firing decisions)
``episode``     a simulated episode (``sim.simulation.Simulation.step`` per packet) and the counterfactual at each
                firing (save, drive forward, restore)
``metrics``     collisions (bump onsets), per minute, firings, false alarms, the counterfactual per firing and per
                approach
``matching``    a random reflex's firing rate: the reference cell's on the same seed, read from the MLflow store
``report``      the comparison of arms over seeds (collisions avoided per seed, paired with no reflex; the random
                reflex as its own row): table, figure, JSON, a summary MLflow run
                (``python -m transfer.control.report SWEEP``)
==============  =====================================================================================================

Nothing here reads a Hydra config; ``transfer.experiments.reflex_control`` and ``transfer.live`` do.
"""
from transfer.control.loop import BY_BEHAVIOUR, BY_REFLEX, ControlLoop, ControlRecord, Decision, ReplayMismatch
from transfer.control.reflex import RandomReflex, Reflex, ReflexDef, ReflexError, make_reflex

__all__ = ["ReflexDef", "Reflex", "RandomReflex", "make_reflex", "ReflexError", "ControlLoop", "ControlRecord", "Decision", "ReplayMismatch",
           "BY_BEHAVIOUR", "BY_REFLEX"]
