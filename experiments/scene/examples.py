"""A small example scene as a dict (the docs' example; the tests build on it)."""

import copy

BLOCK_SCENE = {
    "name": "block_drop",
    "domain": {"dim": 2, "size": [1.0, 1.0], "n_grid": 32},
    "gravity": [0, -9.81],
    "walls": {"default": {"type": "separate"}, "bottom": {"type": "sticky", "friction": 0.5}},
    "time": {"duration": 0.1, "fps": 20},
    "objects": {
        "block": {"shape": {"type": "box", "size": [0.2, 0.2]}, "position": [0.5, 0.5],
                  "material": {"type": "elastic", "E": 1.0e5, "nu": 0.3, "density": 1000}, "velocity": [0, -1]},
    },
    "emitters": {
        "jet": {"position": [0.5, 0.1], "width": 0.05, "direction": [0, 1], "speed": 2.0,
                "material": {"type": "water"}, "stop": 0.1},
    },
    "profiles": {"quick": {"domain": {"n_grid": 16}}},
}


def block_scene(**changes) -> dict:
    """A fresh copy of BLOCK_SCENE with top-level keys replaced."""
    d = copy.deepcopy(BLOCK_SCENE)
    d.update(changes)
    return d
