"""The `sweep` command line.

Each subcommand lives in its own module under `experiments/commands/` and exposes
`register(subparsers)`; this module only assembles them and turns input errors into exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import commands
from .errors import ConfigError, StorageError, disk_fault


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sweep", description="Run, store and summarise MLS-MPM parameter sweeps and scenes.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as err:
        print(f"sweep {args.command}: error: {err}", file=sys.stderr)
        return err.exit_code
    except OSError as err:
        if not disk_fault(err):
            raise
        print(f"sweep {args.command}: error: {StorageError(str(err))}", file=sys.stderr)
        return StorageError.exit_code
    except KeyboardInterrupt:
        print("sweep: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The `sweep` console script: `main`, then out without Python's teardown of the modules a sweep loads,
    0.6-0.7 s after every command (experiments.quick_exit). An exception main lets through exits as usual."""
    from .quick_exit import leave

    leave(main())


if __name__ == "__main__":
    entry()
