"""Download published robot logs, checked against the sha256 sums kept in ``conf/data/<name>.yaml``.

``python -m transfer.logs fetch clemson-roomba`` puts the five RoombaCI light-bump logs in
``runs/data/clemson-roomba/`` (``--dest`` elsewhere); ``--mirror DIR_OR_URL`` reads the same file
names from a local folder or an http(s)/file base URL instead of the published URLs.

A data set file (``conf/data/*.yaml``) has the keys ``name``, ``description``, ``source`` (a page
for people), ``url`` (a template with ``{file}`` and ``{ref}``), ``ref`` (default ref for files
without their own), ``mapping`` (the ``conf/real`` mapping that reads the files) and ``files``: a
list of ``{name, sha256, ref?, size?}``.

Every file is streamed into a temporary file beside its destination while its sha256 is computed,
and renamed to its final name only when the hash matches; a mismatch is refused (the temporary
file is deleted) with an error naming the file and both hashes.  A file already present with the
right hash is not downloaded again; one with a wrong hash is downloaded again (and replaced only by
a verified copy).  Only the standard library (``urllib``) is used; progress is shown with ``tqdm``.
"""

from __future__ import annotations

import hashlib
import http.client
import os
import re
import tempfile
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import yaml
from tqdm import tqdm

from irobot.paths import conf_dir

__all__ = ["DATA_CONF_DIR", "DEFAULT_ROOT", "FetchError", "FetchResult", "available_datasets", "fetch",
           "load_dataset", "sha256_of"]

#: ``conf/data`` of the project this package lives in.
DATA_CONF_DIR = conf_dir() / "data"
#: Where data sets go by default (relative to the current directory, like Hydra's ``runs/``).
DEFAULT_ROOT = Path("runs") / "data"
_KEYS = ("name", "description", "source", "url", "ref", "mapping", "files")
_FILE_KEYS = ("name", "sha256", "ref", "size")
_CHUNK = 1 << 16
_TIMEOUT_S = 60.0


class FetchError(RuntimeError):
    """A data set could not be fetched or verified; the message names the file and what was expected."""


@dataclass
class FetchResult:
    """One file of a fetch: where it is, where it came from, and whether it was downloaded now."""

    name: str
    path: Path
    source: str
    sha256: str
    downloaded: bool
    size: int


def available_datasets(conf_dir: Path = DATA_CONF_DIR) -> list[str]:
    """Names of the data sets in ``conf/data``."""
    return sorted(p.stem for p in conf_dir.glob("*.yaml"))


def load_dataset(name: str | Path, conf_dir: Path = DATA_CONF_DIR) -> dict[str, Any]:
    """A data set description from its name in ``conf/data`` or a YAML path, checked key by key."""
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = conf_dir / f"{name}.yaml"
    if not path.is_file():
        raise FetchError(f"{path}: no such data set; available in {conf_dir}: {available_datasets(conf_dir)}")
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise FetchError(f"{path}: cannot read the data set file ({exc})") from exc
    if not isinstance(data, dict):
        raise FetchError(f"{path}: expected a mapping with keys {_KEYS}, got {type(data).__name__}")
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise FetchError(f"{path}: unknown key(s) {unknown}; expected {_KEYS}")
    data.setdefault("name", path.stem)
    url = data.get("url")
    if not isinstance(url, str) or "{file}" not in url:
        raise FetchError(f"{path}: key 'url' must be a URL template containing {{file}} (and optionally {{ref}}), "
                         f"got {url!r}")
    files = data.get("files")
    if not isinstance(files, list) or not files:
        raise FetchError(f"{path}: key 'files' must be a non-empty list of {{name, sha256, ref?, size?}}")
    seen = set()
    for i, entry in enumerate(files):
        where = f"{path}: files[{i}]"
        if not isinstance(entry, dict):
            raise FetchError(f"{where}: expected a mapping with keys {_FILE_KEYS}, got {entry!r}")
        unknown = sorted(set(entry) - set(_FILE_KEYS))
        if unknown:
            raise FetchError(f"{where}: unknown key(s) {unknown}; expected {_FILE_KEYS}")
        fname = entry.get("name")
        if not isinstance(fname, str) or not fname or Path(fname).name != fname or fname in (".", ".."):
            raise FetchError(f"{where}: key 'name' must be a plain file name (no folders), got {fname!r}")
        if fname in seen:
            raise FetchError(f"{where}: file {fname!r} is listed twice")
        seen.add(fname)
        digest = entry.get("sha256")
        if not isinstance(digest, str) or not re.fullmatch(r"[0-9a-f]{64}", digest.lower()):
            raise FetchError(f"{where} ({fname}): key 'sha256' must be 64 hexadecimal digits, got {digest!r}")
        entry["sha256"] = digest.lower()
        if "{ref}" in url and not (entry.get("ref") or data.get("ref")):
            raise FetchError(f"{where} ({fname}): the url template has {{ref}} but neither the file nor the "
                             f"data set gives a 'ref'")
    data["_source"] = str(path)
    return data


def sha256_of(path: str | Path) -> str:
    """Hex sha256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


def _is_url(text: str) -> bool:
    return urllib.parse.urlsplit(text).scheme in ("http", "https", "file")


def _source_url(spec: dict[str, Any], entry: dict[str, Any], mirror: str | Path | None) -> str:
    quoted = urllib.parse.quote(entry["name"])
    if mirror is None:
        return spec["url"].format(file=quoted, ref=entry.get("ref") or spec.get("ref") or "")
    text = str(mirror)
    if _is_url(text):
        return text.rstrip("/") + "/" + quoted
    folder = Path(text)
    if not folder.is_dir():
        raise FetchError(f"--mirror {text}: not a folder and not an http(s):// or file:// URL")
    return (folder.resolve() / entry["name"]).as_uri()


def _download(url: str, tmp, total: int | None, label: str, progress: bool | None) -> tuple[str, int]:
    """Stream ``url`` into the open file ``tmp``: ``(sha256, bytes)``."""

    h = hashlib.sha256()
    n = 0
    request = urllib.request.Request(url, headers={"User-Agent": "gvf-transfer-fetch"})
    with urllib.request.urlopen(request, timeout=_TIMEOUT_S) as response:
        length = response.headers.get("Content-Length")
        total = int(length) if length and length.isdigit() else total
        with tqdm(total=total, unit="B", unit_scale=True, unit_divisor=1024, desc=label, leave=False,
                  disable=None if progress is None else not progress) as bar:
            for chunk in iter(lambda: response.read(_CHUNK), b""):
                tmp.write(chunk)
                h.update(chunk)
                n += len(chunk)
                bar.update(len(chunk))
    return h.hexdigest(), n


def fetch(
    name: str | Path,
    dest: str | Path | None = None,
    mirror: str | Path | None = None,
    *,
    progress: bool | None = None,
    log: Callable[[str], None] | None = print,
) -> list[FetchResult]:
    """Fetch every file of data set ``name`` into ``dest`` (default ``runs/data/<name>``), verified.

    ``mirror``: a local folder, or an ``http(s)://`` / ``file://`` base URL, holding the same file
    names.  ``progress``: None shows a bar only on a terminal.  Every file is tried; if any fails
    (network error, or a sha256 that does not match -- that file is refused, not kept), a
    :class:`FetchError` lists them all after the others are in place.
    """
    spec = load_dataset(name)
    dest = Path(dest) if dest is not None else DEFAULT_ROOT / spec["name"]
    say = log or (lambda _msg: None)
    try:
        dest.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FetchError(f"{dest}: cannot create the destination folder ({exc})") from exc
    results: list[FetchResult] = []
    errors: list[str] = []
    for entry in spec["files"]:
        fname, expected = entry["name"], entry["sha256"]
        target = dest / fname
        if target.is_file():
            have = sha256_of(target)
            if have == expected:
                results.append(FetchResult(fname, target, str(target), have, False, target.stat().st_size))
                say(f"{fname}: already present, sha256 verified ({target})")
                continue
            say(f"{fname}: present but sha256 {have} != expected {expected}; fetching it again")
        url = _source_url(spec, entry, mirror)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{fname}.", suffix=".part", dir=dest)
        try:
            with os.fdopen(fd, "wb") as tmp:
                got, size = _download(url, tmp, entry.get("size"), fname, progress)
            if got != expected:
                errors.append(f"{fname}: sha256 mismatch, refused (not kept): expected {expected}, got {got} "
                              f"({size} bytes from {url})")
                continue
            os.chmod(tmp_name, 0o644)                   # mkstemp makes it 0600
            os.replace(tmp_name, target)
        except (urllib.error.URLError, http.client.HTTPException, OSError, ValueError) as exc:
            reason = exc if isinstance(exc, urllib.error.HTTPError) else getattr(exc, "reason", None) or exc
            errors.append(f"{fname}: cannot download {url} ({reason})")
            continue
        finally:
            if os.path.exists(tmp_name):
                os.unlink(tmp_name)
        results.append(FetchResult(fname, target, url, got, True, size))
        say(f"{fname}: fetched from {url} ({size} bytes, sha256 verified)")
    if errors:
        hint = "" if mirror is not None else " (offline? use --mirror DIR_OR_URL)"
        raise FetchError(f"{spec['name']}: {len(errors)} of {len(spec['files'])} file(s) failed{hint}:\n  "
                         + "\n  ".join(errors))
    say(f"{spec['name']}: {len(results)} file(s) verified in {dest}"
        + (f"; read them with --format {spec['mapping']}" if spec.get("mapping") else ""))
    return results
