"""engine.launch.fast: launches that skip Taichi's Python argument handling run the same kernel with the
arguments of each call (scalars that change, arrays whose contents change, another array), and anything it
does not handle goes through Taichi."""

import numpy as np
import taichi as ti

from engine import runtime
from engine.launch import fast


def _kernels():
    runtime.init(arch="cpu", threads=None, precision="f32")
    acc = ti.field(ti.f64, 8)

    @ti.kernel
    def add(row: ti.i32, scale: ti.f64, io: ti.types.ndarray()):
        for i in range(io.shape[0]):
            ti.atomic_add(acc[row], scale * io[i])

    @ti.kernel
    def add_template(row: ti.i32, f: ti.template()):
        acc[row] += f[0]

    return acc, add, add_template


def test_fast_launches_follow_every_argument():
    acc, add, _ = _kernels()
    quick = fast(add)
    a, b = np.arange(4, dtype=np.float32), np.full(3, 10.0, np.float32)
    quick(0, 1.0, a)  # the first call goes through Taichi and keeps a context for `a`
    quick(1, 2.0, a)  # another row and scale through the kept context
    a[:] = 1.0  # the kept context reads the array where it is: new contents are seen
    quick(2, 0.5, a)
    quick(3, 1.0, b)  # another array: a context of its own
    quick(3, 1.0, b)
    assert quick._kinds == ("int", "float", "array") and len(quick._contexts) == 2
    assert acc.to_numpy()[:4].tolist() == [6.0, 12.0, 2.0, 60.0]


def test_fast_matches_taichi_launches_and_falls_back_for_templates():
    acc, add, add_template = _kernels()
    acc.fill(0.0)
    x = np.linspace(0.0, 1.0, 7).astype(np.float32)
    for k in range(5):
        add(4, 0.1 * k, x)
        fast(add)(5, 0.1 * k, x)  # a fresh wrapper each time: first calls through Taichi too
    quick = fast(add)
    for k in range(5):
        quick(6, 0.1 * k, x)
    out = acc.to_numpy()
    assert out[4] == out[5] == out[6] and out[4] > 0
    f = ti.field(ti.f64, 1)
    f[0] = 3.0
    t = fast(add_template)
    assert t._kinds is None  # a template argument: Taichi's own call
    t(7, f)
    t(7, f)
    assert acc[7] == 6.0


def test_arrays_of_finished_runs_are_let_go_and_new_ones_still_launch_fast():
    """Every simulation brings its own argument arrays: past MAX_CONTEXTS the oldest context goes, and the
    calls with newer arrays keep taking the fast path (a fallback to Taichi's call for every later array
    would cost a warm worker ~35 us a launch from its ninth point on)."""
    from engine.launch import MAX_CONTEXTS

    acc, add, _ = _kernels()
    acc.fill(0.0)
    quick = fast(add)
    arrays = [np.full(2, float(k), np.float32) for k in range(MAX_CONTEXTS + 4)]
    for a in arrays:
        quick(0, 1.0, a)
        quick(0, 1.0, a)
    assert len(quick._contexts) == MAX_CONTEXTS
    assert id(arrays[-1]) in {k[0] for k in quick._contexts}
    assert acc[0] == sum(4.0 * k for k in range(MAX_CONTEXTS + 4))
