"""Point directories `DIR/points/<hash>/`: their files, the content hash and the DONE marker.

A point directory holds `config.json` (what to run), then, written by the worker, `run.nc`,
`metrics.json`, `provenance.json`, `error.txt` (failures only), `log.txt` (worker output) and last
`DONE` (JSON with the status), moved into place with os.replace. A directory without a readable
`DONE` is unfinished: it is cleaned and redone.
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
OUTPUTS = (RUN_FILE, RUN_FILE + ".tmp", METRICS, PROVENANCE, ERROR, DONE)
HASH_LENGTH = 16


def content_hash(payload: Any) -> str:
    """sha256 of the sorted-key JSON of `payload` (first HASH_LENGTH hex digits)."""
    text = to_json(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_LENGTH]


def point_payload(scene: dict, record: dict, metrics: list, engine_version: str) -> dict:
    """What a point's hash covers: the resolved scene, what is recorded and measured, and the engine."""
    return {"scene": scene, "record": record, "metrics": metrics, "engine_version": engine_version}


def point_dir(sweep_dir: str | os.PathLike, key: str) -> Path:
    return Path(sweep_dir) / POINTS / key


def read_done(pdir: str | os.PathLike) -> dict | None:
    """The DONE record, or None if the point is not finished (missing or unreadable marker)."""
    try:
        done = read_json(Path(pdir) / DONE)
    except (OSError, json.JSONDecodeError):
        return None
    return done if isinstance(done, dict) and "status" in done else None


def write_done(pdir: str | os.PathLike, record: dict) -> None:
    write_json_atomic(Path(pdir) / DONE, record)


def clean_outputs(pdir: str | os.PathLike) -> None:
    """Remove what an unfinished attempt left behind (keeps config.json and the log being written)."""
    pdir = Path(pdir)
    for name in OUTPUTS:
        try:
            (pdir / name).unlink()
        except FileNotFoundError:
            pass
    for tmp in pdir.glob(".*.tmp"):
        tmp.unlink(missing_ok=True)


def reset(pdir: str | os.PathLike) -> None:
    """Remove an unfinished point directory entirely."""
    shutil.rmtree(pdir, ignore_errors=True)


def prepare(pdir: str | os.PathLike, config: dict) -> None:
    """Fresh point directory with its config.json (an unfinished one is cleared first)."""
    pdir = Path(pdir)
    if pdir.exists():
        reset(pdir)
    pdir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(pdir / CONFIG, config)
