"""experiments.quick_exit: a process leaves without Python's teardown, but with what a normal exit does
that the sweep relies on: Taichi's kernel cache written, other threads finished, atexit handlers run, the
output flushed, the exit code kept."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent("""
    import atexit, sys, threading, time
    from pathlib import Path
    from experiments.quick_exit import leave

    out = Path(sys.argv[1])
    if sys.argv[2] == "taichi":
        from engine import runtime
        runtime.init(threads=1)
        import taichi as ti
        f = ti.field(ti.f32, 8)

        @ti.kernel
        def fill(a: ti.f32):
            for i in f:
                f[i] = a * i

        fill(2.0)
        print("sum", f.to_numpy().sum())
    atexit.register(lambda: (out / "atexit").write_text("ran"))
    threading.Thread(target=lambda: (time.sleep(0.3), (out / "thread").write_text("done"))).start()
    sys.stdout.write("last line, unflushed")
    leave(7)
""")


def run(tmp_path: Path, mode: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    script = tmp_path / "leaving.py"  # a file: Taichi reads a kernel's source from it
    script.write_text(SCRIPT)
    return subprocess.run([sys.executable, str(script), str(tmp_path), mode], capture_output=True, text=True,
                          env=env, timeout=300)


def test_leave_keeps_the_code_the_output_the_threads_and_the_atexit_handlers(tmp_path):
    out = run(tmp_path, "plain")
    assert out.returncode == 7, out.stderr
    assert out.stdout.endswith("last line, unflushed")
    assert (tmp_path / "thread").read_text() == "done"  # joined, not cut off
    assert (tmp_path / "atexit").read_text() == "ran"
    assert not (tmp_path / "cache").exists()  # no Taichi runtime: nothing started, nothing written


def test_leave_writes_the_kernel_cache_of_a_taichi_runtime_it_started(tmp_path):
    out = run(tmp_path, "taichi")
    assert out.returncode == 7, out.stderr
    assert "sum 56.0" in out.stdout and out.stdout.endswith("last line, unflushed")
    cache = tmp_path / "cache"
    assert (cache / "ticache.tcb").is_file() and list(cache.glob("*.tic"))  # the index and the kernels
