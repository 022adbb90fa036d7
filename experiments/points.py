"""Point directories `DIR/points/<hash>/`: their files, the content hash and the DONE marker.

A point directory holds `config.json` (what to run, and `code`: the code digest it is run with), then,
written by the worker, `run.nc`, `metrics.json`, `provenance.json`, `error.txt` (failures only),
`log.txt` (worker output) and last `DONE` (JSON with the status and the size, modification time and
sha256 of each file above), moved into place with os.replace. A directory without a readable `DONE`,
or whose files no longer match it (`damage`), is unfinished: it is cleaned and redone. A killed point
keeps its `checkpoint.npz` and `run.nc` through the cleaning, so that the redo continues from the
checkpoint (when the same code runs it). A finished point whose `code` is not this checkout's digest
is `stale`.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

from .storage import RUN_FILE, read_json, to_json, write_json_atomic

POINTS = "points"
CONFIG = "config.json"
DONE = "DONE"
METRICS = "metrics.json"
PROVENANCE = "provenance.json"
ERROR = "error.txt"
LOG = "log.txt"
LOCK = ".lock"
CHECKPOINT = "checkpoint.npz"
OUTPUTS = (RUN_FILE, RUN_FILE + ".tmp", METRICS, PROVENANCE, ERROR, DONE)
RESUMABLE = (RUN_FILE, CHECKPOINT)  # kept by clean_outputs while a checkpoint exists
UNCHECKED = (DONE, LOG, LOCK, CHECKPOINT)  # not covered by DONE's file record
HASH_LENGTH = 16
BLOCK = 1 << 20


def content_hash(payload: Any) -> str:
    """sha256 of the sorted-key JSON of `payload` (first HASH_LENGTH hex digits)."""
    text = to_json(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_LENGTH]


def point_payload(scene: dict, record: dict, metrics: list, engine_version: str) -> dict:
    """What a point's hash covers: the resolved scene, what is recorded and measured, and the engine."""
    return {"scene": scene, "record": record, "metrics": metrics, "engine_version": engine_version}


def point_dir(sweep_dir: str | os.PathLike, key: str) -> Path:
    return Path(sweep_dir) / POINTS / key


def read_done(pdir: str | os.PathLike, *, verify: bool = True) -> dict | None:
    """The DONE record, or None if the point is not finished: missing or unreadable marker, or (with
    `verify`) a file whose size or modification time differs from the record (see `damage`)."""
    try:
        done = read_json(Path(pdir) / DONE)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    if not isinstance(done, dict) or "status" not in done:
        return None
    if verify and damage(pdir, done) is not None:
        return None
    return done


def sha256(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(BLOCK):
            h.update(chunk)
    return h.hexdigest()


def file_record(pdir: str | os.PathLike, known: dict | None = None) -> dict[str, dict]:
    """{name: {size, mtime_ns, sha256}} of the point's result files (not DONE, the log, lock, checkpoint).
    A file whose size and modification time are those of `known` (the point's earlier record) keeps its
    recorded checksum instead of being read again (a rewritten metrics.json beside an unchanged run.nc)."""
    pdir = Path(pdir)
    out = {}
    for p in sorted(pdir.iterdir()):
        if p.is_file() and p.name not in UNCHECKED and not p.name.startswith("."):
            st = p.stat()
            was = (known or {}).get(p.name)
            now = {"size": st.st_size, "mtime_ns": st.st_mtime_ns}
            same = isinstance(was, dict) and "sha256" in was and all(was.get(k) == v for k, v in now.items())
            out[p.name] = {**now, "sha256": was["sha256"] if same else sha256(p)}
    return out


def damage(pdir: str | os.PathLike, done: dict | None = None, *, full: bool = False) -> str | None:
    """What is wrong with a finished point's files against its DONE record (None: intact, or no record).
    Cheap by default (size and modification time); `full` also compares the sha256 of each file."""
    pdir = Path(pdir)
    if done is None:
        done = read_done(pdir, verify=False)
    files = (done or {}).get("files")
    if not isinstance(files, dict):
        return None  # not finished, or finished before checksums were recorded
    for name, want in files.items():
        p = pdir / name
        try:
            st = p.stat()
        except OSError:
            return f"{name} is missing"
        if st.st_size != want.get("size"):
            return f"{name} has {st.st_size} bytes, {want.get('size')} when the point finished"
        if st.st_mtime_ns != want.get("mtime_ns") and not full:
            return f"{name} was modified after the point finished"
        if full and sha256(p) != want.get("sha256"):
            return f"{name} does not match its checksum"
    return None


def write_done(pdir: str | os.PathLike, record: dict, *, known: dict | None = None) -> None:
    """Write DONE (last), recording the size, mtime and checksum of every result file of the point (`known`:
    an earlier record whose checksums stand for files unchanged since, see `file_record`)."""
    pdir = Path(pdir)
    write_json_atomic(pdir / DONE, {**record, "files": file_record(pdir, known)})


def clean_outputs(pdir: str | os.PathLike) -> None:
    """Remove what an unfinished attempt left behind (keeps config.json and the log being written, and
    run.nc with checkpoint.npz while there is a checkpoint to continue from)."""
    pdir = Path(pdir)
    keep = RESUMABLE if (pdir / CHECKPOINT).is_file() else ()
    for name in OUTPUTS:
        if name in keep:
            continue
        try:
            (pdir / name).unlink()
        except FileNotFoundError:
            pass
    for tmp in pdir.glob(".*.tmp"):
        tmp.unlink(missing_ok=True)


def _same_point(pdir: Path, config: dict) -> bool:
    """The directory's config.json is the same point run by the same code (a checkpoint may continue it)."""
    try:
        stored = read_json(pdir / CONFIG)
        return stored.get("key") == config.get("key") and stored.get("code") == config.get("code")
    except (OSError, ValueError, AttributeError):
        return False


def stored_code(pdir: str | os.PathLike) -> str | None:
    """The code digest (experiments.code_digest) the point was run with: `code` in its config.json
    (None for points run before digests were recorded, or an unreadable config)."""
    try:
        code = read_json(Path(pdir) / CONFIG).get("code")
    except (OSError, ValueError, AttributeError):
        return None
    return code if isinstance(code, str) else None


def stale(pdir: str | os.PathLike, code: str) -> bool:
    """Whether a point directory holds a result of other code than `code` (or of unknown code)."""
    return stored_code(pdir) != code


def reset(pdir: str | os.PathLike) -> None:
    """Remove an unfinished point directory entirely."""
    shutil.rmtree(pdir, ignore_errors=True)


def prepare(pdir: str | os.PathLike, config: dict) -> None:
    """Point directory with its config.json: an unfinished one of the same point is cleaned (keeping a
    checkpoint to continue from), anything else there is cleared first."""
    pdir = Path(pdir)
    if (pdir / CHECKPOINT).is_file() and _same_point(pdir, config):
        clean_outputs(pdir)
        (pdir / DONE).unlink(missing_ok=True)
    elif pdir.exists():
        reset(pdir)
    pdir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(pdir / CONFIG, config)
