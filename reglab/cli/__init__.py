"""The ``reglab`` command (:mod:`reglab.cli.commands`)."""

from reglab.cli.commands import entry, main

__all__ = ["entry", "main"]
