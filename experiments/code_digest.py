"""The code digest: a hash of the source files that shape a result, stored with every sweep point.

    code_digest()        # 16 hex digits, computed once per process

It covers the engine (`engine/**/*.py`), the scene layer that builds a simulation from a config
(`experiments/scene/**/*.py`), the metrics (`experiments/metrics/**/*.py`) and the run file's layout
version (`experiments.storage.LAYOUT_VERSION`). Each file enters as its path relative to its package's
parent (`engine/solver.py`) and its bytes, in sorted order, so the digest is the same in every checkout
of the same code and changes with any edit of those files (a comment included: a digest cannot tell).
`sweep run` and `sweep status` compare it with the digest a point was run with (its `config.json`) and
call the point stale when they differ.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
from collections.abc import Mapping
from pathlib import Path

PACKAGES = ("engine", "experiments.scene", "experiments.metrics")  # their *.py files, recursively
LENGTH = 16


def package_dir(name: str) -> Path:
    """The folder of an importable package, found without importing it (the engine would start Taichi)."""
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise ImportError(f"no package {name!r}")
    return Path(next(iter(spec.submodule_search_locations)))


def digest_of(folders: Mapping[str, Path], extra: Mapping[str, object] | None = None) -> str:
    """sha256 over every `*.py` under each folder, named `<label>/<relative path>`, in sorted order,
    then the `extra` items (sorted by key)."""
    files: dict[str, Path] = {}
    for label, folder in folders.items():
        for p in Path(folder).rglob("*.py"):
            rel = p.relative_to(folder)
            if p.is_file() and "__pycache__" not in rel.parts:
                files[f"{label}/{rel.as_posix()}"] = p
    h = hashlib.sha256()
    for name in sorted(files):
        data = files[name].read_bytes()
        h.update(f"{name}\0{len(data)}\0".encode())
        h.update(data)
    for key in sorted(extra or {}):
        h.update(f"{key}={extra[key]}\0".encode())
    return h.hexdigest()[:LENGTH]


def source_folders() -> dict[str, Path]:
    """{label: folder} of the packages the digest covers (label: the package path, engine/...)."""
    return {name.replace(".", "/"): package_dir(name) for name in PACKAGES}


@functools.cache
def code_digest() -> str:
    """The digest of this process's code (computed on first use: a few dozen files, a few ms)."""
    from .storage import LAYOUT_VERSION

    return digest_of(source_folders(), {"storage_layout": LAYOUT_VERSION})
