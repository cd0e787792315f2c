"""The ``mhandling`` command line: thin typer commands that parse, call and print."""

from mhandling.cli.app import app, main

__all__ = ["app", "main"]
