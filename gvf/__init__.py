"""The GVF core: general value functions learned online from a robot's stream (Sherstan & Pilarski).

* :mod:`gvf.learners` -- TD(lambda) Hordes (accumulating, replacing, true online), GTD(lambda), Autostep: one
  :class:`gvf.learners.Learner` protocol, :func:`gvf.learners.make_learner`;
* :mod:`gvf.features` -- tile coding (:class:`gvf.features.TileCoder`) and feature specs;
* :mod:`gvf.topology` -- layers of GVFs whose predictions feed the next layer (the paper's Fig. 2, Fig. 5);
* :mod:`gvf.mixture` -- Hedge / AdaHedge over several predictors of one signal (the bank and the safe arm);
* :mod:`gvf.evaluation` -- the ideal prediction (the true return of a finished log) and its NRMSE;
* :mod:`gvf.policies` -- target policies and the importance sampling ratio rho;
* :mod:`gvf.advisers` -- frozen GVFs as plain files (weights + feature spec + question).

It imports :mod:`irobot` at most, never the simulator or the pipeline.
"""
