"""``python -m transfer.logs fetch``: sha256-verified downloads from a real loopback HTTP server and a mirror folder.

The server serves the copies of the real Roomba logs in ../shared (never copied into the project); it can flip a
byte of chosen files, as a corrupted transfer would.
"""

import hashlib
import http.server
import threading
import urllib.parse

import pytest
import yaml
from logs_tables import CLEMSON_DIR, PROJECT_ROOT, needs_clemson

from irobot.logs import load_log
from irobot.logs.fetch import DATA_CONF_DIR, FetchError, fetch, load_dataset, sha256_of
from transfer.logs.__main__ import main

SPEC = load_dataset("clemson-roomba")
NAMES = [f["name"] for f in SPEC["files"]]
ROWS = {"LightBump_R3_wall_1.txt": 2943, "LightBump_R3_corner_1.txt": 2943, "LightBump_R6_wall_1.txt": 2945,
        "LightBump_R6_wall_2.txt": 2946, "LightBump_R6_corner_1.txt": 2945}


class _Server:
    """A loopback HTTP server in a thread: serves CLEMSON_DIR under /logs/, flips a byte of files in ``corrupt``."""

    def __init__(self):
        self.corrupt: set[str] = set()
        self.requests: list[str] = []
        outer = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                name = urllib.parse.unquote(self.path.rsplit("/", 1)[-1])
                outer.requests.append(name)
                path = CLEMSON_DIR / name
                if not self.path.startswith("/logs/") or not path.is_file():
                    self.send_error(404, "no such file")
                    return
                data = bytearray(path.read_bytes())
                if name in outer.corrupt:
                    data[len(data) // 2] ^= 0x01            # one bit flipped in transit
                self.send_response(200)
                self.send_header("Content-Type", "text/plain")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(bytes(data))

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/logs"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(5)


@pytest.fixture
def server():
    s = _Server()
    yield s
    s.close()


def test_conf_lists_the_published_files_with_their_checksums():
    assert SPEC["name"] == "clemson-roomba" and SPEC["mapping"] == "clemson_lightbump"
    assert sorted(NAMES) == sorted(ROWS)
    for entry in SPEC["files"]:
        assert entry["ref"] and len(entry["ref"]) == 40
        url = SPEC["url"].format(file=entry["name"], ref=entry["ref"])
        assert url == ("https://raw.githubusercontent.com/mathman93/RoombaCI-Clemson/"
                       f"{entry['ref']}/Data_Files/2021_Fall/{entry['name']}")


@needs_clemson
def test_conf_checksums_are_those_of_the_shared_copies():
    assert sorted(p.name for p in CLEMSON_DIR.glob("LightBump_*.txt")) == sorted(NAMES)
    for entry in SPEC["files"]:
        assert sha256_of(CLEMSON_DIR / entry["name"]) == entry["sha256"], entry["name"]
        assert (CLEMSON_DIR / entry["name"]).stat().st_size == entry["size"]


@needs_clemson
def test_fetch_over_http_verifies_then_skips_verified_files(server, tmp_path):
    dest = tmp_path / "data"
    results = fetch("clemson-roomba", dest=dest, mirror=server.url, progress=False, log=None)
    assert [r.name for r in results] == NAMES and all(r.downloaded for r in results)
    assert sorted(server.requests) == sorted(NAMES)
    for r in results:
        assert r.path == dest / r.name and r.source == f"{server.url}/{r.name}"
        assert r.path.read_bytes() == (CLEMSON_DIR / r.name).read_bytes()
    assert sorted(p.name for p in dest.iterdir()) == sorted(NAMES)          # no temporary files left
    server.requests.clear()
    again = fetch("clemson-roomba", dest=dest, mirror=server.url + "/", progress=False, log=None)
    assert server.requests == [] and not any(r.downloaded for r in again)


@needs_clemson
def test_file_corrupted_in_transit_is_refused(server, tmp_path, capsys):
    bad = "LightBump_R6_wall_2.txt"
    server.corrupt.add(bad)
    data = bytearray((CLEMSON_DIR / bad).read_bytes())
    data[len(data) // 2] ^= 0x01
    got = hashlib.sha256(bytes(data)).hexdigest()
    expected = next(f["sha256"] for f in SPEC["files"] if f["name"] == bad)
    dest = tmp_path / "data"
    assert main(["fetch", "clemson-roomba", "--mirror", server.url, "--dest", str(dest), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "1 of 5 file(s) failed" in err
    assert f"{bad}: sha256 mismatch, refused (not kept): expected {expected}, got {got}" in err
    assert sorted(p.name for p in dest.iterdir()) == sorted(set(NAMES) - {bad})   # not kept, no .part left
    server.corrupt.clear()
    server.requests.clear()
    assert main(["fetch", "clemson-roomba", "--mirror", server.url, "--dest", str(dest), "--no-progress"]) == 0
    assert server.requests == [bad]                                    # only the refused file again
    assert sha256_of(dest / bad) == expected
    assert f"{bad}: fetched from {server.url}/{bad}" in capsys.readouterr().out


@needs_clemson
def test_present_file_with_wrong_hash_is_fetched_again(server, tmp_path, capsys):
    dest = tmp_path / "data"
    dest.mkdir()
    stale = dest / NAMES[0]
    stale.write_text("not the published file\n")
    fetch("clemson-roomba", dest=dest, mirror=server.url, progress=False)
    assert "present but sha256" in capsys.readouterr().out
    assert stale.read_bytes() == (CLEMSON_DIR / NAMES[0]).read_bytes()


@needs_clemson
def test_missing_file_on_the_mirror_names_file_and_url(server, tmp_path, capsys):
    url = server.url.replace("/logs", "/elsewhere")
    assert main(["fetch", "clemson-roomba", "--mirror", url, "--dest", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"{NAMES[0]}: cannot download {url}/{NAMES[0]} (HTTP Error 404" in err
    assert list(tmp_path.iterdir()) == []


@needs_clemson
def test_fetch_from_a_mirror_folder(tmp_path, capsys):
    dest = tmp_path / "data"
    assert main(["fetch", "clemson-roomba", "--mirror", str(CLEMSON_DIR), "--dest", str(dest)]) == 0
    out = capsys.readouterr().out
    assert f"clemson-roomba: 5 file(s) verified in {dest}; read them with --format clemson_lightbump" in out
    for name in NAMES:
        assert (dest / name).read_bytes() == (CLEMSON_DIR / name).read_bytes()
    assert main(["fetch", "clemson-roomba", "--mirror", str(CLEMSON_DIR), "--dest", str(dest)]) == 0
    assert out.count("sha256 verified") == 5 and capsys.readouterr().out.count("already present") == 5


@needs_clemson
def test_default_destination_is_runs_data(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    results = fetch("clemson-roomba", mirror=CLEMSON_DIR, progress=False, log=None)
    assert {r.path for r in results} == {tmp_path.joinpath("runs", "data", "clemson-roomba", n).relative_to(tmp_path)
                                         for n in NAMES}
    assert all((tmp_path / "runs" / "data" / "clemson-roomba" / n).is_file() for n in NAMES)


@needs_clemson
def test_fetched_logs_load_with_the_clemson_mapping(server, tmp_path):
    dest = tmp_path / "data"
    fetch("clemson-roomba", dest=dest, mirror=server.url, progress=False, log=None)
    for name in NAMES:
        table, report = load_log(dest / name, format=SPEC["mapping"])
        assert len(table) == ROWS[name], name
        assert report.metadata["robot"] == "create2" and not [i for i in report.issues if i.action == "error"]
        assert table["light_bump_center_left_signal"].between(0, 4095).all()


def test_dataset_and_mirror_errors(tmp_path):
    with pytest.raises(FetchError, match=rf"no_such_set\.yaml: no such data set; available in {DATA_CONF_DIR}: "
                                         r"\[.*'clemson-roomba'"):
        fetch("no_such_set", dest=tmp_path)
    with pytest.raises(FetchError, match=r"--mirror .*nowhere: not a folder and not an http\(s\):// or file:// URL"):
        fetch("clemson-roomba", dest=tmp_path, mirror=tmp_path / "nowhere", log=None)
    spec = yaml.safe_load((DATA_CONF_DIR / "clemson-roomba.yaml").read_text())
    spec["files"][1]["sha256"] = "abc"
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(spec))
    with pytest.raises(FetchError, match=r"bad\.yaml: files\[1\] \(LightBump_R3_corner_1\.txt\): key 'sha256' must "
                                         r"be 64 hexadecimal digits, got 'abc'"):
        load_dataset(bad)
    spec["files"][1]["sha256"] = "0" * 64
    spec["files"][1]["name"] = "../escape.txt"
    bad.write_text(yaml.safe_dump(spec))
    with pytest.raises(FetchError, match=r"files\[1\]: key 'name' must be a plain file name"):
        load_dataset(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(FetchError, match=r"bad\.yaml: expected a mapping with keys"):
        load_dataset(bad)


def test_fetch_help_lists_the_data_sets(capsys):
    with pytest.raises(SystemExit):
        main(["fetch", "--help"])
    out = capsys.readouterr().out
    assert "clemson-roomba" in out and "--mirror" in out and "--dest" in out
    assert (PROJECT_ROOT / "conf" / "data" / "clemson-roomba.yaml").is_file()
