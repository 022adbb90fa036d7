"""Verified results, files readable by others, and disk faults that damage nothing."""

from __future__ import annotations

import errno
import os
import shutil
import stat
import subprocess
from pathlib import Path

import pytest
from sweep_helpers import sweep, write

from experiments import cli, points
from experiments.errors import StorageError
from experiments.executors import record_crash
from experiments.storage import write_json_atomic


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("verified")
    f = write(tmp)
    old = os.umask(0o022)
    try:
        r = sweep("run", f, "--out", "out", cwd=tmp)
    finally:
        os.umask(old)
    assert r.returncode == 0, r.stderr
    return tmp, f


def _status(out: Path, capsys, *extra: str) -> tuple[int, str]:
    rc = cli.main(["status", str(out), *extra])
    return rc, capsys.readouterr().out


def test_done_records_checksums_and_files_follow_the_umask(finished):
    tmp, _ = finished
    out = tmp / "out"
    for pdir in (out / "points").iterdir():
        done = points.read_done(pdir)
        assert set(done["files"]) >= {"config.json", "run.nc", "metrics.json", "provenance.json"}
        for name, rec in done["files"].items():
            assert rec["size"] == (pdir / name).stat().st_size and rec["sha256"] == points.sha256(pdir / name)
        for name in ("DONE", "metrics.json", "provenance.json", "config.json", "run.nc"):
            assert stat.S_IMODE((pdir / name).stat().st_mode) == 0o644, name
    for name in ("summary.csv", "sweep.json", "metrics.nc"):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o644, name


def test_damaged_point_is_reported_and_redone(finished, capsys):
    tmp, f = finished
    out = tmp / "out"
    pdir = sorted((out / "points").iterdir())[0]
    run = pdir / "run.nc"
    rc, text = _status(out, capsys)
    assert rc == 0 and "damaged" not in text

    # same size and mtime, one byte flipped: only the full check sees it
    st = run.stat()
    data = bytearray(run.read_bytes())
    data[len(data) // 2] ^= 0xFF
    run.write_bytes(bytes(data))
    os.utime(run, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert _status(out, capsys)[0] == 0
    rc, text = _status(out, capsys, "--verify")
    assert rc == 1 and "damaged" in text and "checksum" in text

    # truncated to half: the cheap check sees it; status, collect and run say so, run redoes it
    with open(run, "r+b") as fh:
        fh.truncate(st.st_size // 2)
    assert points.read_done(pdir) is None and "run.nc has" in points.damage(pdir)
    rc, text = _status(out, capsys)
    assert rc == 1 and "damaged" in text and pdir.name in text
    assert cli.main(["collect", str(out)]) == 0
    assert "damaged" in capsys.readouterr().err
    r = sweep("run", f, "--out", "out", cwd=tmp)
    assert r.returncode == 0 and "damaged" in r.stderr and "1 to run" in r.stderr, r.stderr
    assert points.read_done(pdir)["status"] == "ok" and points.damage(pdir, full=True) is None


def test_crash_on_a_full_disk_records_no_result(tmp_path, monkeypatch):
    pdir = tmp_path / "p"
    pdir.mkdir()
    (pdir / points.LOG).write_text("...\nOSError: [Errno 28] No space left on device\n")
    with pytest.raises(StorageError, match="disk"):
        record_crash(pdir, "worker process exited with code 1", 1.0)
    assert points.read_done(pdir) is None and not (pdir / points.ERROR).exists()

    (pdir / points.LOG).write_text("killed\n")

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("experiments.executors.write_text_atomic", full)
    with pytest.raises(StorageError):
        record_crash(pdir, "worker process killed by signal SIGKILL", 1.0)
    assert points.read_done(pdir) is None


def test_disk_full_in_the_sweep_is_one_message(tmp_path, monkeypatch, capsys):
    f = write(tmp_path)

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "out" / "sweep.json"))

    monkeypatch.setattr("experiments.sweep.run_sweep", full)
    rc = cli.main(["run", str(f), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 3 and err.count("error:") == 1 and "No space left" in err and "Traceback" not in err


def _can_mount() -> bool:
    return os.geteuid() == 0 and shutil.which("mount") is not None


@pytest.mark.slow
@pytest.mark.skipif(not _can_mount(), reason="needs root to mount a small tmpfs")
def test_sweep_on_a_full_disk_then_rerun(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(disk)]).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        f = write(tmp_path)
        out = disk / "out"
        r = sweep("run", f, "--out", out, "--only", "E=1000", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        first = next((out / "points").iterdir())
        stamps = {p.name: p.stat().st_mtime_ns for p in first.iterdir()}
        free = shutil.disk_usage(disk).free
        filler = disk / "filler"
        with open(filler, "wb") as fh:  # leave about 24 KiB
            fh.write(b"\0" * max(free - 24 * 1024, 0))
        r = sweep("run", f, "--out", out, cwd=tmp_path)
        assert r.returncode == 3, r.stderr
        assert r.stderr.count("error:") == 1 and "Traceback" not in r.stderr and "free space" in r.stderr
        assert {p.name: p.stat().st_mtime_ns for p in first.iterdir()} == stamps  # complete point untouched
        assert points.damage(first, full=True) is None
        filler.unlink()
        r = sweep("run", f, "--out", out, cwd=tmp_path)
        assert r.returncode == 0 and "1 already done, 1 to run" in r.stderr, r.stderr
        assert all(points.read_done(p)["status"] == "ok" for p in (out / "points").iterdir())
    finally:
        subprocess.run(["umount", str(disk)])


def test_atomic_json_follows_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        write_json_atomic(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o640
