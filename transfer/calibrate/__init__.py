"""The calibration's command lines (the library is :mod:`transfer.sim2real.calibration`):

    python -m transfer.calibrate experiment=lightbump_transfer real.path=A.txt,B.txt budget=60 seed=0 \\
        out=conf/sim/domain/calibrated_robot.yaml [objective=prediction]
    python -m transfer.calibrate.study proxy|loo ...

:mod:`transfer.calibrate.app` is the Hydra app (``--help`` lists the settings), :mod:`transfer.calibrate.study` the
measurements of the calibration on real logs.
"""
