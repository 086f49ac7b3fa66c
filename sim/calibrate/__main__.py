"""``python -m sim.calibrate ...``: the Hydra app (:func:`sim.calibrate.app.main`)."""
from .app import main

if __name__ == "__main__":
    main()
