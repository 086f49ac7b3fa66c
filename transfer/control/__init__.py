"""Prediction-driven fixed responses (Pavlovian control; Modayil & Sutton 2014): a learned prediction, a threshold
and a hand-made response, in one closed loop for simulation and the robot.

==============  =====================================================================================================
``reflex``      :class:`ReflexDef` (``conf/reflex/*.yaml``: the predictions watched, the threshold, the response) and
                :class:`Reflex`, its state machine with known action probabilities mu
``loop``        :class:`ControlLoop`: per packet the learning row, the topology's step, the reflex or the behaviour;
                the offline replay of a closed-loop log (same predictions, same firing decisions)
``episode``     a simulated episode (``sim.simulation.Simulation.step`` per packet) and the counterfactual at each
                firing (save, drive forward, restore)
``metrics``     collisions (bump onsets), per minute, firings, false alarms, prevented bumps
``report``      the comparison of arms over seeds: table, figure, JSON, a summary MLflow run
                (``python -m transfer.control.report SWEEP``)
==============  =====================================================================================================

Nothing here reads a Hydra config; ``transfer.experiments.reflex_control`` and ``transfer.live`` do.
"""
from transfer.control.loop import BY_BEHAVIOUR, BY_REFLEX, ControlLoop, ControlRecord, Decision, ReplayMismatch
from transfer.control.reflex import Reflex, ReflexDef, ReflexError

__all__ = ["ReflexDef", "Reflex", "ReflexError", "ControlLoop", "ControlRecord", "Decision", "ReplayMismatch",
           "BY_BEHAVIOUR", "BY_REFLEX"]
