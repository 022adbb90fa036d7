"""Sweep point workers.

    python -m experiments.worker POINT_DIR     # run one point in this process (`--isolation process`)
    python -m experiments.worker DIR_A DIR_B   # run these points as one batch (`--batch N`)
    python -m experiments.worker --serve       # a warm worker: point after point, Taichi kept warm

A point reads `POINT_DIR/config.json`, runs it with `run_scene`, computes its metrics and writes
`metrics.json`, `provenance.json`, `error.txt` (failures) and, last, the `DONE` marker, holding the point's
lock throughout.

A warm worker reads point directories from stdin, one per line, and runs them one at a time in the same
process, so the imports, the Taichi runtime and the solver cache (fields and compiled kernels) stay warm.
While a point runs, the process's stdout and stderr (Taichi's C++ output included) go to that point's
`log.txt`. After each point it answers on the file descriptor `$SWEEP_REPLY_FD` with one JSON line:
`{"dir": ..., "status": ..., "rss": bytes}`; `{"dir": ..., "respawn": true}` (then it exits without touching
the point) when the point needs a Taichi runtime this process cannot switch to (another thread count,
arch or precision): the supervisor starts a fresh worker for it.

A line that is a JSON list of point directories is one batch (`sweep run --batch N`): the points run
together as worlds of engine batches (`run_points`, experiments.batch_runner), each written as soon as
its run ended (then a line `{"dir": ..., "ended": status}`), the output going to the first point's
`log.txt`; the reply is one line `{"dirs": [...], "statuses": [...], "rss": bytes}` (or
`{"dirs": [...], "respawn": true}`).
"""

from __future__ import annotations

import fcntl
import json
import os
import sys
import time
import traceback
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from . import checkpoint, points
from .errors import disk_fault
from .provenance import collect as collect_provenance
from .provenance import now
from .runner import FAILED, RunOutcome, run_scene
from .storage import write_json_atomic, write_text_atomic

EXIT_BUSY = 3  # another process holds the point's lock


class PointBusy(RuntimeError):
    """Another process holds the point's lock."""


def _lock(pdir: Path):
    fh = open(pdir / points.LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise PointBusy(f"{pdir} is being run by another process") from None
    return fh


def run_point(point_dir: str | os.PathLike) -> dict:
    """Run the point in `point_dir` unless it is already DONE; return its DONE record."""
    pdir = Path(point_dir)
    done = points.read_done(pdir)
    if done is not None:
        return done
    lock = _lock(pdir)
    try:
        done = points.read_done(pdir)  # finished while we waited for the lock
        if done is not None:
            return done
        points.clean_outputs(pdir)
        return _run_locked(pdir)
    finally:
        lock.close()


def point_threads(cfg: dict) -> int | None:
    """The Taichi thread count a point asks for (its config, else $MPM_THREADS, else None: all cores)."""
    return cfg.get("threads") or (int(os.environ["MPM_THREADS"]) if os.environ.get("MPM_THREADS") else None)


def _run_locked(pdir: Path) -> dict:
    cfg = json.loads((pdir / points.CONFIG).read_text())
    threads = point_threads(cfg)
    arch = cfg.get("arch", "cpu")
    start = now()
    stepping = _Stepping()
    kernels_before = _compiled_kernels()
    try:
        spec = _load_spec(cfg)
        outcome = run_scene(spec, pdir, record=cfg.get("record"), threads=threads, arch=arch,
                            metrics=cfg.get("metrics") or (), progress=stepping,
                            checkpoint_every=(cfg.get("checkpoint") or {}).get("every", checkpoint.DEFAULT_EVERY))
    except Exception as err:  # scene did not load or build: record it as a failed point
        outcome = _not_run(err, start)
    return _record_point(pdir, cfg, outcome, stepping.seconds, kernels_before)


class _Stepping:
    """A point's progress callback: adds up the wall time its frames spent stepping (s)."""

    def __init__(self) -> None:
        self.seconds = 0.0

    def __call__(self, frame) -> None:
        self.seconds += frame.stats.wall


def _load_spec(cfg: dict):
    from .scene import load_scene

    return load_scene(cfg["scene"], file=cfg.get("scene_file"))


def _not_run(err: Exception, start: str) -> RunOutcome:
    """The outcome of a point whose scene did not load or build (a disk fault is re-raised: no result)."""
    if disk_fault(err):
        raise err
    return RunOutcome(status=FAILED, run_path=None, wall_time=0.0, substeps=0, message=f"{type(err).__name__}: {err}",
                      traceback=traceback.format_exc(), start_time=start, end_time=now())


def _record_point(pdir: Path, cfg: dict, outcome: RunOutcome, stepping: float, kernels_before: int,
                  batch: dict | None = None) -> dict:
    """Write the point's metrics.json, provenance.json, error.txt (failures) and, last, DONE; return DONE's
    record. `batch`: where the point ran in a batch (provenance)."""
    threads, arch = point_threads(cfg), cfg.get("arch", "cpu")
    summary = {"status": outcome.status, "wall_time": outcome.wall_time, "step_time": stepping,
               "substeps": outcome.substeps, "frames": outcome.frames, "message": outcome.message,
               "divergence": outcome.divergence}
    write_json_atomic(pdir / points.METRICS, {**summary, "point": cfg.get("point", {}),
                                              "metrics": outcome.metrics})
    provenance = collect_provenance(
        arch=arch, threads=threads, start=outcome.start_time or now(), end=outcome.end_time or now(),
        wall_time=outcome.wall_time, substeps=outcome.substeps, point=cfg.get("key"))
    _RUN["points"] += 1
    provenance["worker"] = {"pid": os.getpid(), "point_in_process": _RUN["points"], "step_time": stepping,
                            "kernels_compiled": _compiled_kernels() - kernels_before, "origin": ORIGIN}
    if batch is not None:
        provenance["worker"]["batch"] = batch
    write_json_atomic(pdir / points.PROVENANCE, provenance)
    if outcome.status == FAILED:
        write_text_atomic(pdir / points.ERROR, f"{outcome.message}\n\n{outcome.traceback}")
    done = {**summary, "key": cfg.get("key"), "finished": now()}
    points.write_done(pdir, done)
    return done


# ---------------------------------------------------------------------- batches
BUSY = {"status": "busy"}  # the record of a point another process holds


def run_points(point_dirs: list[str | os.PathLike], on_point: Callable[[Path, dict], None] | None = None) -> list[dict]:
    """Run the points of one batch (`sweep run --batch N`) together, as worlds of engine batches
    (experiments.batch_runner); their DONE records, in order (BUSY for a point another process holds).
    Points already DONE are skipped; each point's files are written as soon as its run has ended, and then
    `on_point(point_dir, done)` is called."""
    pdirs = [Path(d) for d in point_dirs]
    dones: dict[Path, dict] = {}
    locks = []
    try:
        todo = []
        for pdir in pdirs:
            done = points.read_done(pdir)
            if done is None:
                try:
                    locks.append(_lock(pdir))
                except PointBusy:
                    done = BUSY
            done = done or points.read_done(pdir)  # finished while we waited for the lock
            if done is not None:
                dones[pdir] = done
                continue
            points.clean_outputs(pdir)
            todo.append(pdir)
        if todo:
            _note_shared_log(todo)
            dones.update(_run_batch_locked(todo, on_point))
    finally:
        for lock in locks:
            lock.close()
    return [dones[p] for p in pdirs]


def _note_shared_log(pdirs: list[Path]) -> None:
    """The worker's output of a batch goes to its first point's log.txt; the others say where it is."""
    for pdir in pdirs[1:]:
        with open(pdir / points.LOG, "a") as fh:
            fh.write(f"batch of {len(pdirs)} points: the worker's output is in ../{pdirs[0].name}/{points.LOG}\n")


def _run_batch_locked(pdirs: list[Path], on_point: Callable[[Path, dict], None] | None) -> dict[Path, dict]:
    from .batch_runner import BatchMember, run_batch

    cfgs = [json.loads((p / points.CONFIG).read_text()) for p in pdirs]
    start, kernels_before = now(), _compiled_kernels()
    keys = [c.get("key") for c in cfgs]
    dones: dict[Path, dict] = {}
    members, where, clocks = [], [], []
    for k, (pdir, cfg) in enumerate(zip(pdirs, cfgs, strict=True)):
        try:
            spec = _load_spec(cfg)
        except Exception as err:  # this scene does not load: it fails alone
            dones[pdir] = _record_point(pdir, cfg, _not_run(err, start), 0.0, kernels_before,
                                        {"points": keys, "index": k})
            continue
        clocks.append(_Stepping())
        where.append(k)
        members.append(BatchMember(spec, pdir, record=cfg.get("record"), metrics=cfg.get("metrics") or (),
                                   progress=clocks[-1]))

    def ended(i: int, outcome: RunOutcome) -> None:
        k = where[i]
        dones[pdirs[k]] = _record_point(pdirs[k], cfgs[k], outcome, clocks[i].seconds, kernels_before,
                                        {"points": keys, "index": k})
        if on_point is not None:
            on_point(pdirs[k], dones[pdirs[k]])

    if members:
        run_batch(members, threads=point_threads(cfgs[0]), arch=cfgs[0].get("arch", "cpu"), on_end=ended)
    return dones


_RUN = {"points": 0}  # points this process has run
ORIGIN = "interpreter"  # how this process began: "interpreter", or "forked" (experiments.forked_workers)


def _compiled_kernels() -> int:
    """Kernel instances Taichi compiled (or loaded from its cache) in this process so far (0 before start)."""
    from engine import runtime

    return runtime.compiled_kernel_count() if runtime.info() else 0


def die_with_parent() -> None:
    """With $SWEEP_PARENT_PID set (by the executors), get SIGKILL when the launching process dies, so a
    killed sweep leaves no orphan worker behind to race its resumed self (Linux only)."""
    parent = os.environ.get("SWEEP_PARENT_PID")
    if not parent or not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != int(parent):  # the parent died before prctl took effect
        os._exit(1)


# ---------------------------------------------------------------------- warm worker
def fits_runtime(cfg: dict) -> bool:
    """Whether this process's Taichi runtime (if started) can run the point: same arch, threads, precision."""
    from engine import runtime

    have = runtime.info()
    if not have:
        return True
    precision = ((cfg.get("scene") or {}).get("numerics") or {}).get("precision", "f32")
    threads = point_threads(cfg)
    return (have["arch"] == cfg.get("arch", "cpu") and have["precision"] == precision
            and (threads is None or have["threads"] == threads))


def resident_bytes() -> int:
    """Resident set size of this process (bytes)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


@contextmanager
def output_to(path: Path):
    """Send this process's fds 1 and 2 to `path` (appending), then to /dev/null again."""
    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.close(null)


def warm_up() -> None:
    """Import what every point needs before the first one arrives (the runtime starts with that point):
    the engine, the scene layer, every metric, and xarray with what its first Dataset loads (its chunk
    managers: dask and more, 0.3 s). About 0.6 s that a prestarted worker spends while the sweep is being
    planned rather than in its first point."""
    import xarray as xr

    import engine  # noqa: F401

    from . import metrics
    from .scene import load_scene  # noqa: F401

    metrics.load_all()
    xr.Dataset({"warm": ("x", [0.0])})


def serve(commands=None, reply_fd: int | None = None) -> int:
    """The warm worker loop: one point directory per line of `commands` (stdin), one JSON reply line each."""
    commands = commands if commands is not None else sys.stdin
    reply_fd = int(os.environ["SWEEP_REPLY_FD"]) if reply_fd is None else reply_fd
    reply = os.fdopen(reply_fd, "w", buffering=1)
    warm_up()
    for line in iter(commands.readline, ""):
        if not line.strip():
            continue
        if line.startswith("["):  # a batch: a JSON list of point directories
            if not _serve_batch([Path(d) for d in json.loads(line)], reply):
                return 0
            continue
        pdir = Path(line.strip())
        if not fits_runtime(_read_config(pdir)):
            reply.write(json.dumps({"dir": str(pdir), "respawn": True}) + "\n")
            return 0
        t0 = time.perf_counter()
        with output_to(pdir / points.LOG):
            try:
                done = run_point(pdir)
                print(f"worker {os.getpid()}: {pdir.name}: {done['status']} in {done['wall_time']:.2f} s",
                      file=sys.stderr)
            except PointBusy as err:
                print(f"worker: {err}", file=sys.stderr)
                done = BUSY
        reply.write(json.dumps({"dir": str(pdir), "status": done.get("status"), "rss": resident_bytes(),
                                "seconds": time.perf_counter() - t0}) + "\n")
    return 0


def _read_config(pdir: Path) -> dict:
    try:
        return json.loads((pdir / points.CONFIG).read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def _serve_batch(pdirs: list[Path], reply) -> bool:
    """One batch of the warm worker loop: a line `{"dir", "ended": status}` as each point has ended (its files
    written), then the reply `{"dirs", "statuses", "rss", "seconds"}` (True); or ask for a fresh worker
    (`{"dirs", "respawn": true}`; False: this one exits) when a point needs another runtime."""
    if not all(fits_runtime(_read_config(p)) for p in pdirs):
        reply.write(json.dumps({"dirs": [str(p) for p in pdirs], "respawn": True}) + "\n")
        return False
    t0 = time.perf_counter()
    with output_to(pdirs[0] / points.LOG):
        dones = run_points(pdirs, lambda p, done: reply.write(json.dumps({"dir": str(p), "ended": done["status"]})
                                                              + "\n"))
        print(f"worker {os.getpid()}: batch of {len(pdirs)}: "
              + ", ".join(f"{p.name} {d.get('status')}" for p, d in zip(pdirs, dones, strict=True))
              + f" in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    reply.write(json.dumps({"dirs": [str(p) for p in pdirs], "statuses": [d.get("status") for d in dones],
                            "rss": resident_bytes(), "seconds": time.perf_counter() - t0}) + "\n")
    return True


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    die_with_parent()
    if argv == ["--serve"]:
        return serve()
    if not argv or any(a.startswith("-") for a in argv):
        print("usage: python -m experiments.worker POINT_DIR [POINT_DIR ...] | --serve", file=sys.stderr)
        return 2
    if len(argv) > 1:  # one batch (`--isolation process` with --batch)
        dones = run_points(argv)
        print(f"worker: batch of {len(argv)}: " + ", ".join(d.get("status") for d in dones), file=sys.stderr)
        return 0
    try:
        done = run_point(argv[0])
    except PointBusy as err:
        print(f"worker: {err}", file=sys.stderr)
        return EXIT_BUSY
    print(f"worker: {argv[0]}: {done['status']} in {done['wall_time']:.2f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    from .quick_exit import leave  # without Python's teardown (0.2-0.7 s a worker; experiments.quick_exit)

    leave(main())
