"""What a point will cost, estimated from its resolved scene (a dict) without sampling or building it.

    est = estimate(scene)
    est.substeps     # ~ duration * (c + v) / (cfl dx), or duration / fixed_dt
    est.particles    # ~ sampled particle count (sampling.count, else ppc * filled cells)
    est.work         # substeps * particles: the scheduling key (longest first)
    compile_key(scene)  # points with equal keys share compiled kernels in a warm worker

c is the largest P-wave (sound) speed of the scene's materials, v the fastest initial or emitted speed plus
the free-fall speed over the domain height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Estimate:
    substeps: float
    particles: float

    @property
    def work(self) -> float:
        return self.substeps * self.particles


def _wave_speed(material: dict) -> float:
    from engine.materials import make_material

    params = {k: v for k, v in material.items() if k != "type"}
    try:
        return make_material(material["type"], **params).p_wave_speed()
    except (KeyError, TypeError, ValueError):
        return 0.0


def _bodies(scene: dict) -> list[dict]:
    return [*(scene.get("objects") or {}).values(), *(scene.get("emitters") or {}).values()]


def _speed(body: dict) -> float:
    if "speed" in body:
        return float(body.get("speed") or 0.0)
    return math.hypot(*[float(c) for c in (body.get("velocity") or [0.0])])


def _shape_measure(shape: dict, dim: int) -> float | None:
    """Area (2D) or volume (3D) of the simple shapes; None for the others."""
    kind = shape.get("type")
    if kind == "box":
        return math.prod(float(s) for s in shape["size"])
    if kind in ("disk", "sphere"):
        r = float(shape.get("radius", 0.0))
        return math.pi * r * r if dim == 2 else 4.0 / 3.0 * math.pi * r**3
    if kind in ("ellipse", "ellipsoid"):
        axes = [float(a) for a in shape.get("radii") or []]
        return (math.pi if dim == 2 else 4.0 / 3.0 * math.pi) * math.prod(axes) if axes else None
    return None


def _particles(scene: dict, dx: float, dim: int, cells: float) -> float:
    n = 0.0
    for body in (scene.get("objects") or {}).values():
        sampling = body.get("sampling") or {}
        if sampling.get("count"):
            n += float(sampling["count"])
            continue
        measure = _shape_measure(body.get("shape") or {}, dim)
        ppc = float(sampling.get("ppc") or 4.0)
        n += ppc * (measure / dx**dim if measure is not None else 0.1 * cells)
    for e in (scene.get("emitters") or {}).values():  # an emitter fills about a tenth of the box
        n += float(e.get("ppc") or 4.0) * 0.1 * cells
    return max(n, 1.0)


def estimate(scene: dict) -> Estimate:
    dom, t = scene.get("domain") or {}, scene.get("time") or {}
    size = [float(s) for s in dom.get("size") or [1.0]]
    dim = int(dom.get("dim") or len(size))
    dx = float(dom.get("dx") or size[0] / float(dom.get("n_grid") or 64))
    duration = float(t.get("duration") or 0.0)
    cells = math.prod(s / dx for s in size)
    particles = _particles(scene, dx, dim, cells)
    if t.get("fixed_dt"):
        return Estimate(duration / float(t["fixed_dt"]), particles)
    bodies = _bodies(scene)
    c = max([_wave_speed(b.get("material") or {}) for b in bodies] or [0.0])
    g = math.hypot(*[float(x) for x in scene.get("gravity") or [0.0]])
    v = max([_speed(b) for b in bodies] or [0.0]) + math.sqrt(2.0 * g * max(size))
    cfl = float(t.get("cfl") or 0.4)
    steps = duration * (c + v) / (cfl * dx)
    max_dt = t.get("max_dt")
    if max_dt:
        steps = max(steps, duration / float(max_dt))
    return Estimate(steps, particles)


def compile_key(scene: dict) -> str:
    """What decides the compiled kernels of a point (dimension, grid, numerics, material kinds, emitters)."""
    dom, num = scene.get("domain") or {}, scene.get("numerics") or {}
    kinds = sorted({f"{(b.get('material') or {}).get('type')}:{(b.get('material') or {}).get('model', '')}"
                    for b in _bodies(scene)})
    return "|".join(map(str, (dom.get("dim"), dom.get("n_grid"), dom.get("dx"), tuple(dom.get("size") or ()),
                              num.get("kernel"), num.get("transfer"), num.get("precision"), tuple(kinds),
                              bool(scene.get("emitters")))))
