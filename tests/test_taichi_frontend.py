"""The memo on Taichi's source excerpts (engine.taichi_frontend) must give Taichi's own text for every
statement of the engine's kernels: the excerpts end up in the IR, and the IR is the offline cache's key."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import json
import numpy as np
import engine.taichi_frontend as fe
fe.VERIFY = True
from engine import Domain, Elastic, ParticleSet, Simulation, Snow, Water
g = (np.arange(8) + 0.5) / 8 * 0.2
lattice = np.stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")], axis=1)
objects = [ParticleSet("jelly", lattice + 0.2, Elastic(E=2e4), volume=0.04),
           ParticleSet("snow", lattice + [0.6, 0.3], Snow(E=1.4e5), volume=0.04),
           ParticleSet("water", lattice + [0.4, 0.6], Water(), volume=0.04)]
sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), objects, threads=1)
frames = list(sim.frames(0.01, 400.0))
print(json.dumps({**fe.STATS, 'sources': fe.SOURCE_STATS, 'wrap': fe.WRAP_STATS, 'classes': fe.CLASS_STATS}))
"""


def test_memoized_excerpts_are_taichis_own():
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, cwd=ROOT, timeout=900,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(Path.home()),
                            "MPM_THREADS": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    stats = json.loads(r.stdout.strip().splitlines()[-1])
    assert stats["misses"] > 500  # every statement of the kernels went through it
    assert stats["hits"] > stats["misses"]  # and most were repeats (inlined funcs, static unrolling)
    assert stats["mismatches"] == 0
    sources = stats["sources"]  # each function's source read once (engine.taichi_frontend.memoize_sources)
    assert sources["misses"] > 20 and sources["hits"] > sources["misses"] and sources["mismatches"] == 0
    wrap = stats["wrap"]  # short lines taken as they are, each checked against textwrap's own wrap
    assert wrap["short"] > 1000 and wrap["short"] > wrap["wrapped"] and wrap["mismatches"] == 0
    classes = stats["classes"]  # every @ti.kernel and @ti.func's class check, against inspect's answer
    assert classes["checks"] > 50 and classes["mismatches"] == 0


def _lines_and_hints():
    """Every line of the engine's sources with the caret lines Taichi would put under a few of its spans,
    and lines made to sit at textwrap's edges."""
    made = ["", " ", "    ", "x", "  x", "x  ", "  x  y  ", "a" * 79, "a" * 80, "a" * 80 + " ", "a" * 81,
            " " * 80, " " * 81, "x\ty", "\tx", "x\xa0", "x\xa0 ", "a-b-c -- d ", "x\u2003", "x\r", "é" * 80]
    for path in sorted((ROOT / "engine").rglob("*.py")):
        for code in path.read_text().splitlines():
            made.append(code)
            for col, width in ((0, len(code)), (len(code) - len(code.lstrip()), 3), (len(code) // 2, 1)):
                hint = " " * col + "^" * width
                made.append(hint + " " * (len(code) - len(hint)))
    return made


def test_short_lines_as_they_are_is_textwrap_for_every_line():
    import textwrap

    from engine.taichi_frontend import WRAP_STATS, short_lines_wrapper

    fast, slow = short_lines_wrapper(textwrap.TextWrapper)(width=80), textwrap.TextWrapper(width=80)
    lines = _lines_and_hints()
    assert len(lines) > 10_000
    short = WRAP_STATS["short"]
    assert [t for t in lines if fast.wrap(t) != slow.wrap(t)] == []
    assert WRAP_STATS["short"] - short > len(lines) // 2  # most lines took the short way
    narrow, narrow_slow = short_lines_wrapper(textwrap.TextWrapper)(width=12), textwrap.TextWrapper(width=12)
    assert [t for t in lines[:3000] if narrow.wrap(t) != narrow_slow.wrap(t)] == []
    indented = short_lines_wrapper(textwrap.TextWrapper)(width=80, initial_indent="> ")  # not plain: textwrap's
    assert indented.wrap("  x ") == textwrap.TextWrapper(width=80, initial_indent="> ").wrap("  x ")
