"""``python -m reglab`` is the ``reglab`` command."""

from reglab.cli.commands import entry

entry()
