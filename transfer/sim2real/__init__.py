"""The transfer pipeline (Sherstan & Pilarski, Sec. V.A and Fig. 6): what builds a sim-to-real transfer run, from plain
typed values.  The offline experiment (``transfer.experiments.transfer``) and the live loop (``transfer.live``) both
compose it; neither imports the other, and nothing here reads a Hydra config (``transfer.config.transfer_inputs`` and
``adviser_plan`` turn a composed config into the values below).

==================  =================================================================================================
``inputs``          :class:`TransferInputs` (the arm, the questions, the real GVFs' features and learner) and
                    :class:`AdviserPlan` (where the arm's advisers come from: URIs, or training in which simulator)
``questions``       :class:`Question`; the learning table of a log (feature signals + one cumulant per question)
``sessions``        the simulated sessions an adviser learns from, and their per-seed variation
``calibration``     real-to-sim calibration (CMA-ES over the robot, each log's scene profiled out) and
                    ``calibration.plan``: which calibrated simulator an adviser learns in (none, leave-one-log-out,
                    all; nested leave-one-out for the runs that choose hyperparameters), and which logs it read
``training``        an adviser learned on simulated sessions, frozen, cached, logged and registered
``adviser_store``   an adviser in MLflow: logged as an artifact and a registered pyfunc model, loaded from URIs
``sources``         the arm's advisers: loaded from URIs or trained (in simulation, on recorded logs, or both)
``reallogs``        recorded logs read as the experiment's ``real`` mapping says; a pool without the scored log
``bank``            the bank arms' scene hypotheses
``growth``          a bank that grows while the log plays: the trigger (how much of the stream the bank explains)
``arms``            the arms (none, frozen, warm_start, prior, ensemble, bank, safe): what each one differs in
``simcache``        simulated sessions cached by the content of their config, shared by parallel jobs
``diagnostics``     the advice's zero-shot error and TD errors, the bank's weights
``topology``        the arm's topology on the real stream: frozen adviser layers, the real GVFs (warm start, prior)
==================  =================================================================================================
"""
from transfer.sim2real.calibration.plan import CalibrationPlan, CalibrationRecord, calibrate_sim, calibration_variants
from transfer.sim2real.inputs import AdviserPlan, TransferInputs, Variation
from transfer.sim2real.questions import (
           Question,
           QuestionRow,
           question_column,
           question_groups,
           question_table,
           rho_column,
)
from transfer.sim2real.sessions import simulate_sessions, vary_session
from transfer.sim2real.sources import obtain_advisers, run_variants, trains
from transfer.sim2real.topology import ArmTopology, arm_topology
from transfer.sim2real.training import train_adviser

__all__ = ["TransferInputs", "AdviserPlan", "Variation", "Question", "question_column", "question_groups",
           "question_table", "QuestionRow", "rho_column", "simulate_sessions", "vary_session", "CalibrationPlan",
           "CalibrationRecord", "calibrate_sim", "calibration_variants", "train_adviser", "obtain_advisers", "run_variants",
           "trains", "ArmTopology", "arm_topology"]
