"""``python -m transfer.report``: :func:`transfer.report.cli.main`."""
import sys

from transfer.report.cli import main

sys.exit(main())
