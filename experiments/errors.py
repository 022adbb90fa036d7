"""User-facing input errors: one clear message naming the key path and the file; exit code 2."""

from __future__ import annotations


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
