"""User-facing input errors: one clear message naming the key path and the file; exit code 2."""

from __future__ import annotations

import errno
import re


class ConfigError(ValueError):
    """Bad input in a config, a CLI option or a parameter.

    `where` is the key path (e.g. ``objects[1].material.E``), `file` the config file if any.
    The CLI prints ``str(err)`` without a traceback and exits with code 2.
    """

    exit_code = 2

    def __init__(self, message: str, where: str | None = None, file: str | None = None):
        self.message, self.where, self.file = message, where, file
        super().__init__(str(self))

    def __str__(self) -> str:
        loc = f"{self.where}: " if self.where else ""
        src = f" (in {self.file})" if self.file else ""
        return f"{loc}{self.message}{src}"


class ConfigErrors(ConfigError):
    """Several problems found at once; printed one per line."""

    def __init__(self, errors: list[ConfigError]):
        self.errors = errors
        super().__init__("\n".join(str(e) for e in errors))

    def __str__(self) -> str:
        return "\n".join(str(e) for e in self.errors)


DISK_FAULT = re.compile(r"No space left on device|Disk quota exceeded|Read-only file system|"
                        r"Input/output error|errno = (28|122|30|5)\b|\[Errno (28|122|30|5)\]")


def disk_fault(err: BaseException | str) -> bool:
    """Whether an error (or a worker's output) is the disk's fault (full, quota, read-only, I/O) rather
    than the run's: such a point gets no result, so that rerunning after freeing space completes it."""
    if isinstance(err, OSError) and err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO):
        return True
    return bool(DISK_FAULT.search(str(err)))


class StorageError(ConfigError):
    """The disk failed under a sweep (full, quota, read-only, I/O error): one message (exit code 3), nothing complete
    damaged; run the same command again once there is space."""

    exit_code = 3

    def __init__(self, message: str, where: str | None = None):
        super().__init__(f"{message}; nothing complete was damaged: free space and run the same command again",
                         where=where)
