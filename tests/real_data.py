"""Where the tests find the five real Roomba light-bump logs (conf/data/clemson-roomba.yaml): beside the checkout in
``../shared/real/clemson-roomba-lightbump``, else in ``runs/data/clemson-roomba/``, where ``make real-data`` (and
``make run``) put them.  A folder counts only with all five files in it.  Tests that need them skip with
:data:`REASON`, which names the command that fetches them."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
#: the places looked in, in order
PLACES = (ROOT.parent / "shared" / "real" / "clemson-roomba-lightbump", ROOT / "runs" / "data" / "clemson-roomba")
#: the command that puts the logs where the tests look
ENABLE = "make real-data"
NAMES = tuple(f["name"] for f in yaml.safe_load((ROOT / "conf" / "data" / "clemson-roomba.yaml").read_text())["files"])


def find_real_logs(places=PLACES) -> Path | None:
    """The first of ``places`` that holds every one of the five logs, or None."""
    for folder in places:
        if all((Path(folder) / n).is_file() for n in NAMES):
            return Path(folder)
    return None


FOUND = find_real_logs()
#: the folder of the real logs (the first place looked in when they are nowhere: its paths then do not exist)
CLEMSON = FOUND or PLACES[0]
CLEMSON_FILES = sorted(CLEMSON.glob("LightBump_*.txt")) if FOUND else []
REASON = (f"the real Roomba logs are not here (looked in {PLACES[0]} and {PLACES[1]}): `{ENABLE}` fetches them")
needs_real_logs = pytest.mark.skipif(FOUND is None, reason=REASON)
