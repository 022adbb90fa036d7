"""Subcommands of the `sweep` CLI, one module each, each exposing `register(subparsers)`."""
