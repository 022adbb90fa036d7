"""The optional Genesis benchmark: it skips cleanly without genesis-world and its scene check names what differs."""

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))
import genesis_cube  # noqa: E402


def scene(**changes):
    base = dict(n=15625, substeps=1200, cells=[64, 64, 64], E=1e5, nu=0.2, density=1000.0, dt=2e-4,
                walls_m=[0.0, 1.0], start_box_m=[0.38, 0.205, 0.38, 0.62, 0.445, 0.62])
    return dict(base, **changes)


def test_skips_with_one_line_without_genesis():
    # this venv has no genesis-world (the benchmark must never need it here)
    out = subprocess.run([sys.executable, str(BENCH / "genesis_cube.py"), "--genesis-python", sys.executable],
                         capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines() == [
        f"genesis_cube: skipped, no genesis-world in {sys.executable} (give --genesis-python PY)"]


def test_scene_check_accepts_alike_and_names_each_difference():
    assert genesis_cube.same_scene(scene(), scene(dt=2e-4 + 1e-12)) == []
    # Genesis over [0, 1] m puts its walls 3 cells inside: the first version of the benchmark had that
    diffs = genesis_cube.same_scene(scene(), scene(walls_m=[3 / 64, 1 - 3 / 64], n=15624, dt=1e-4))
    assert [d.split(":")[0] for d in diffs] == ["n", "dt", "walls_m"]
    # a cube sampled elsewhere (Genesis is z-up: axes left unswapped)
    moved = genesis_cube.same_scene(scene(), scene(start_box_m=[0.38, 0.38, 0.205, 0.62, 0.62, 0.445]))
    assert [d.split(":")[0] for d in moved] == ["start_box_m"]
