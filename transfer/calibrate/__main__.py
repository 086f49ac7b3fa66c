"""``python -m transfer.calibrate ...``: the Hydra app (:func:`transfer.calibrate.app.main`)."""
from transfer.calibrate.app import main

if __name__ == "__main__":
    main()
