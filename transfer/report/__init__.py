"""Comparison report of a transfer sweep: ``python -m transfer.report EXPERIMENT_OR_SWEEP``.

Reads the ``stage=real`` runs of an MLflow experiment (or of one sweep, by its membership tag) as one pandas table
(``mlflow.search_runs``), counts each config once (its latest run by start time, whatever its status or code
version: a rerun that FAILED is a failure, one still RUNNING is running, not a result) and compares every arm with
learning from scratch under the protocol of ``transfer.report.stats``:

* the real log is the unit: runs are averaged over seeds within a (log, hyperparameters) cell, ratios are taken per
  log, intervals over logs (Student-t and bootstrap); seeds that change nothing are reported as such;
* every arm is scored at the hyperparameters (the swept ``learner.alpha`` / ``learner.lam``, detected from the runs'
  parameters) chosen without looking at the scored log: leave-one-log-out (``loo``, the headline), chosen on
  simulated sessions (``sim``: runs with ``transfer.log_role=sim``), and the optimistic ``oracle``;
* the transfer metrics of Taylor & Stone (2009): jumpstart, asymptotic, total (AUC), transfer ratio, time to
  threshold and the robot time saved; the adaptive step-size learner (``learner=autostep``) is a cell of its own;
* failed runs are counted and shown, never silently averaged away: a configuration with a failed (or running) seed
  on a log is incomplete there, is not chosen by a rule that needs it there, and a log where it is the selected one
  is not scored for that arm (``failed``; ``running``; ``missing`` when never run; ``not selectable without
  leakage`` for a leave-one-out calibrated cell without nested selection runs); ratios are over the logs where both
  arms were scored, with that number of logs beside them;
* counted runs from several code versions are said so (report.md, report.json and a warning on the console).

Writes ``<out>/<name>/report.csv``, ``report.md``, ``report.json`` (keys below), ``per_log.csv``,
``learning_curves.png``, ``sensitivity.png`` (AUC against alpha, one line per arm, a band over logs),
``auc_ratios.png`` and, for arms with advisers, ``zero_shot.csv`` (the advisers' diagnostics before any learning per
cell and log: ``adviser/zero_shot_nrmse``, ``adviser/td_error_5s``, ``bank/settle_s``, from the runs scored at the
LOO-selected values) and ``zero_shot_vs_ratio.png`` (zero-shot NRMSE against the log's AUC ratio); logs them, with the
metrics ``transfer/auc_ratio_<rule>/<arm>`` (+ ``_ci_low``/``_ci_high``), ``transfer/auc_ratio/<arm>`` (= LOO),
``transfer/<metric>/<arm>`` and ``transfer/{zero_shot_nrmse,td_error_5s,bank_settle_s}/<arm>`` (their means over
logs), to the target's report run (tagged
``stage=report``, ``report_for=<name>``) in the experiment ``<experiment>/reports``: made by the first report, updated
by the next ones (``report_revision``; metrics at that step, the ``report/`` artifacts replaced).  The experiment of
the compared runs gets a saved view of the sweep's runs grouped by arm (and by what the sweep varies) and the report
in its description (``transfer.infra.dashboard``); the end of the output says how to open both.
"""
from transfer.report.build import Curves, build_report, cell_key, with_scores
from transfer.report.cli import main, report
from transfer.report.query import latest_per_point, once_per_config, runs_table
from transfer.report.render import REPORT_JSON_KEYS, write_report

__all__ = ["runs_table", "once_per_config", "latest_per_point", "build_report", "with_scores", "cell_key", "Curves",
           "write_report", "REPORT_JSON_KEYS", "report", "main"]
