"""Leaving a process without Python's teardown of its modules and objects.

A process that has imported the sweep's stack (matplotlib, xarray, pandas, dask, h5py, Taichi's library:
some 1,900 modules) spends 0.6-0.7 s in the interpreter's finalization after its last line of work on the
2-core machine, against 0.04 s for `os._exit`: after every `sweep` command, in every warm worker and every
`--isolation process` point. `leave(code)` does what a normal exit does that matters here, then ends the
process: Taichi's program is finalized if this process started one (writing its offline cache's index:
otherwise the kernels it compiled would be compiled again next time), the other non-daemon threads are
joined (as the interpreter joins them), the atexit handlers run (logging's flush among them) and the
standard streams are flushed. What it skips is freeing memory and closing what the code left open; the
sweep's own files are each closed when written (`with` blocks, xarray's and pandas' writers, h5py files
closed at the end of each run)."""

from __future__ import annotations

import atexit
import os
import sys
import threading


def leave(code: int) -> None:
    """Exit with `code` as described above (never returns)."""
    if "taichi" in sys.modules:
        from engine import runtime

        if runtime.info():  # a runtime this process started (importing Taichi starts none)
            import taichi as ti

            ti.reset()
    me = threading.current_thread()
    for t in threading.enumerate():
        if t is not me and not t.daemon:
            t.join()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
