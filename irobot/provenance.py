"""Where a result came from: the code version and the content of the input files.

* :func:`git_commit` -- ``git rev-parse HEAD`` of the checkout, or "unknown";
* :func:`code_version` -- the commit plus a hash of the package sources (``transfer/``, ``sim/``: every ``.py`` and
  ``.urdf``), so an uncommitted edit is a different version too; ``"<commit>+<hash>"``, with ``-dirty`` when the
  sources differ from the commit's;
* :func:`content_hash` -- the sha256 of a file's bytes, or of a folder's files (relative names and bytes), so a log
  rewritten in place under the same name is a different input;
* :func:`machine_kind` -- ``2-core x86_64, no GPU``: the machine kind a figure keeps;
* :func:`source_fingerprint` -- a hash of what some source folders do, not of how they are written down: each
  ``.py`` file's syntax tree without its docstrings (comments are not in the tree), so a cached result made by that
  code stays valid across commits that only touch other folders, comments or docstrings.

Hashes are cached per (path, size, mtime) within a process: a sweep hashes each log once.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import os
import platform
import shutil
import subprocess
from pathlib import Path

__all__ = ["git_commit", "code_version", "content_hash", "machine_kind", "source_fingerprint", "SOURCE_DIRS"]

ROOT = Path(__file__).resolve().parents[1]
SOURCE_DIRS = ("irobot", "sim", "gvf", "transfer")
_SOURCE_SUFFIXES = (".py", ".urdf", ".msg")


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True, cwd=ROOT).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """``git rev-parse HEAD`` of the repository, or "unknown" (no git, or no commit yet)."""
    return _git("rev-parse", "HEAD") or "unknown"


def _sources_hash() -> str:
    h = hashlib.sha256()
    for d in SOURCE_DIRS:
        for p in sorted((ROOT / d).rglob("*")):
            if p.is_file() and p.suffix in _SOURCE_SUFFIXES and "__pycache__" not in p.parts:
                h.update(str(p.relative_to(ROOT)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:12]


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``<commit>[-dirty]+<sources hash>``: changes with any edit of the package sources, committed or not."""
    dirty = _git("status", "--porcelain", "--", *SOURCE_DIRS)
    return f"{git_commit()[:12]}{'-dirty' if dirty else ''}+{_sources_hash()}"


@functools.lru_cache(maxsize=256)
def _hash_file(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def content_hash(path) -> str:
    """sha256 of a file's bytes, or of a folder's files (names relative to it, and bytes), hex."""
    p = Path(path)
    if p.is_file():
        st = p.stat()
        return _hash_file(str(p.resolve()), st.st_size, st.st_mtime_ns)
    if p.is_dir():
        h = hashlib.sha256()
        for f in sorted(x for x in p.rglob("*") if x.is_file() and not x.name.endswith(".lock")):
            h.update(str(f.relative_to(p)).encode() + b"\0" + content_hash(f).encode())
        return h.hexdigest()
    raise FileNotFoundError(f"content_hash: no file or folder at {p}")


def machine_kind() -> str:
    """``2-core x86_64, no GPU``: the cores, the architecture, whether an NVIDIA GPU is visible."""
    gpu = Path("/dev/nvidia0").exists() or shutil.which("nvidia-smi") is not None
    return f"{os.cpu_count()}-core {platform.machine()}, {'a GPU' if gpu else 'no GPU'}"


def _without_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value,
                                                                                                    str):
                node.body = node.body[1:] or [ast.Pass()]
    return tree


def source_fingerprint(dirs, root: Path | str = ROOT, exclude=()) -> str:
    """sha256 (16 hex) over the files of ``dirs`` (relative to ``root``) that make a result: each ``.py`` as its
    syntax tree without docstrings (``ast.dump``: comments, blank lines and docstrings do not count), each ``.urdf``
    as its bytes, with its relative name; ``exclude``: relative paths left out (code that only records provenance)."""
    root = Path(root)
    skip = {Path(x).as_posix() for x in exclude}
    h = hashlib.sha256()
    for d in dirs:
        if not (root / d).is_dir():
            raise FileNotFoundError(f"source_fingerprint: no folder {root / d}")
        for p in sorted((root / d).rglob("*")):
            rel = p.relative_to(root).as_posix()
            if not p.is_file() or "__pycache__" in p.parts or rel in skip or p.suffix not in (".py", ".urdf"):
                continue
            if p.suffix == ".py":
                body = ast.dump(_without_docstrings(ast.parse(p.read_text(), filename=rel))).encode()
            else:
                body = p.read_bytes()
            h.update(rel.encode() + b"\0" + body + b"\0")
    return h.hexdigest()[:16]
