"""The one place the sweep layer reaches the scene layer (`experiments.scene.load_scene`).

`SWEEP_SCENE_LOADER=module:function` (or `/path/to/file.py:function`) swaps in another loader with the
same signature `load_scene(source, profile=None, sets=None, file=None)`; the tests use it for stand-ins.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

ENV = "SWEEP_SCENE_LOADER"


def loader() -> Callable[..., Any]:
    target = os.environ.get(ENV)
    if not target:
        from .scene import load_scene

        return load_scene
    mod_name, _, func = target.rpartition(":")
    if mod_name.endswith(".py"):
        spec = importlib.util.spec_from_file_location(Path(mod_name).stem, mod_name)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    else:
        module = importlib.import_module(mod_name)
    return getattr(module, func)


def load_scene(source: Any, profile: str | None = None, sets: dict | None = None, file: str | None = None) -> Any:
    """`experiments.scene.load_scene` (or the loader named by $SWEEP_SCENE_LOADER)."""
    return loader()(source, profile=profile, sets=sets or {}, file=file)
