"""``python -m labs`` is the ``reglab`` command."""

from labs.cli import entry

entry()
