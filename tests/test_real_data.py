"""Where the tests look for the real Roomba logs (tests/real_data.py): beside the checkout, then where `make real-data`
puts them; a folder counts only when all five logs are in it; a test that skips says which command enables it."""
import re

import real_data
from real_data import NAMES, find_real_logs


def _folder(path, names):
    path.mkdir(parents=True)
    for n in names:
        (path / n).write_text("0.0, 0, 0, 0, 00000000, 00000000, 0, 0, 0, 0, 0, 0;\n")
    return path


def test_the_first_complete_folder_wins(tmp_path):
    shared = tmp_path / "shared" / "real" / "clemson-roomba-lightbump"
    fetched = tmp_path / "runs" / "data" / "clemson-roomba"
    assert find_real_logs((shared, fetched)) is None  # nowhere
    _folder(fetched, NAMES)
    assert find_real_logs((shared, fetched)) == fetched  # only after make real-data
    _folder(shared, NAMES[:4])
    assert find_real_logs((shared, fetched)) == fetched  # four of five beside the checkout do not count
    (shared / NAMES[4]).write_text("x")
    assert find_real_logs((shared, fetched)) == shared  # beside the checkout comes first


def test_the_five_names_and_the_places_are_those_of_the_data_set_and_the_makefile():
    assert sorted(NAMES) == ["LightBump_R3_corner_1.txt", "LightBump_R3_wall_1.txt", "LightBump_R6_corner_1.txt",
                             "LightBump_R6_wall_1.txt", "LightBump_R6_wall_2.txt"]
    makefile = (real_data.ROOT / "Makefile").read_text()
    data = re.search(r"^DATA\s*:=\s*(\S+)\s*$", makefile, re.M).group(1)
    assert real_data.PLACES[1] == real_data.ROOT / data  # where `make real-data` writes
    assert re.search(r"^real-data:.*\n\t.*transfer\.logs fetch clemson-roomba --dest \$\(DATA\)", makefile, re.M)
    assert real_data.PLACES[0] == real_data.ROOT.parent / "shared" / "real" / "clemson-roomba-lightbump"


def test_a_skip_names_the_command_that_enables_it():
    assert "`make real-data`" in real_data.REASON
    assert str(real_data.PLACES[0]) in real_data.REASON and str(real_data.PLACES[1]) in real_data.REASON
    mark = real_data.needs_real_logs.mark
    assert mark.name == "skipif" and mark.kwargs["reason"] == real_data.REASON
    assert mark.args == (real_data.FOUND is None,)
