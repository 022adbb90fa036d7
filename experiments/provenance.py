"""Where and how a point ran: code version, packages, machine, threads and timing (`provenance.json`)."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import socket
import subprocess
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("taichi", "numpy", "xarray", "h5netcdf", "h5py", "pandas", "pydantic", "dask", "distributed",
            "mpm-sweep")
REPO = Path(__file__).resolve().parents[1]


def now() -> str:
    """Current UTC time, ISO 8601."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")


@lru_cache(maxsize=1)
def git_state(repo: str | os.PathLike = REPO) -> dict[str, Any]:
    """{'commit': sha or None, 'dirty': bool or None} of the checkout the code runs from."""

    def git(*args: str) -> str | None:
        try:
            r = subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return r.stdout.strip() if r.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"commit": commit, "dirty": None if status is None else bool(status)}


@lru_cache(maxsize=1)
def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@lru_cache(maxsize=1)
def package_versions() -> dict[str, str | None]:
    """Versions of Python, the packages in PACKAGES and the engine (read once per process: a warm worker
    runs many points with the same ones)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    try:
        from engine import ENGINE_VERSION

        out["engine"] = ENGINE_VERSION
    except Exception:  # pragma: no cover
        out["engine"] = None
    return out


def collect(*, arch: str, threads: int | None, start: str, end: str, wall_time: float, substeps: int,
            **extra: Any) -> dict[str, Any]:
    """The provenance record of one run."""
    taichi_info: dict[str, Any] = {}
    try:
        from engine.runtime import info

        taichi_info = info()
    except Exception:  # pragma: no cover
        pass
    return {
        "git": git_state(),
        "packages": dict(package_versions()),
        "taichi": {"arch": taichi_info.get("arch", arch), "threads": taichi_info.get("threads", threads),
                   "precision": taichi_info.get("precision")},
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(),
        "threads": taichi_info.get("threads", threads),
        "pid": os.getpid(),
        "python_executable": sys.executable,
        "start_time": start,
        "end_time": end,
        "wall_time": wall_time,
        "substeps_total": substeps,
        **extra,
    }
